// Range-checked JSON reads of the sim module (sim/sim_json.h).
#include "sim/sim_json.h"

#include <limits>

namespace testbed {
namespace sim_json {

Json ParseJsonObjectText(const std::string& text, const std::string& source) {
  Json j = ParseJsonText(text, source);
  if (!j.is_object()) JsonCursor{&j, source, ""}.Fail("must be an object, got " + JsonTypeName(j));
  return j;
}

double NumberIn(const JsonCursor& c, double lo, double hi, bool lo_open) {
  const double x = c.Double();
  if (lo_open ? !(x > lo) : !(x >= lo)) {
    c.Fail(std::string(lo_open ? "must be > " : "must be >= ") + JsonNumberText(lo) + ", got " +
           JsonNumberText(x));
  }
  if (!(x <= hi)) c.Fail("must be <= " + JsonNumberText(hi) + ", got " + JsonNumberText(x));
  return x;
}

std::uint64_t NonNegativeUInt64(const JsonCursor& c) {
  const Json& v = *c.value;
  if (v.is_number_unsigned()) return v.get<std::uint64_t>();
  if (v.is_number_integer() && v.get<std::int64_t>() >= 0) return v.get<std::uint64_t>();
  c.Fail("must be a non-negative integer, got " +
         (v.is_number() ? v.dump() : JsonTypeName(v)));
}

void ReadNumber(const JsonObject& o, const char* key, double* out, double lo, double hi,
                bool lo_open) {
  if (auto c = o.Optional(key)) *out = NumberIn(*c, lo, hi, lo_open);
}

void ReadNumber(const JsonObject& o, const char* key, double* out) {
  if (auto c = o.Optional(key)) *out = c->Double();
}

void ReadInt(const JsonObject& o, const char* key, int* out, int lo, int hi) {
  if (auto c = o.Optional(key)) *out = c->IntIn(lo, hi);
}

void ReadInt(const JsonObject& o, const char* key, int* out) {
  if (auto c = o.Optional(key)) *out = c->Int();
}

void ReadNumbers(const JsonObject& o, std::initializer_list<NumberField> fields) {
  for (const NumberField& f : fields) ReadNumber(o, f.key, f.out);
}

void ReadInts(const JsonObject& o, std::initializer_list<IntField> fields) {
  for (const IntField& f : fields) ReadInt(o, f.key, f.out);
}

void ReadUInt64(const JsonObject& o, const char* key, std::uint64_t* out) {
  if (auto c = o.Optional(key)) *out = NonNegativeUInt64(*c);
}

void ReadBool(const JsonObject& o, const char* key, bool* out) {
  if (auto c = o.Optional(key)) *out = c->Bool();
}

void ReadString(const JsonObject& o, const char* key, std::string* out) {
  if (auto c = o.Optional(key)) *out = c->String();
}

void FailInvalid(const JsonCursor& o, const std::string& error) {
  const std::string field = error.substr(0, error.find(' '));
  const bool is_field = !field.empty() && field != "need" &&
                        field.find_first_of("*[") == std::string::npos;
  throw JsonError(o.source, is_field ? o.path + "/" + EscapePointerToken(field) : o.path, error);
}

}  // namespace sim_json
}  // namespace testbed
