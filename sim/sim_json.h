#pragma once
// PRIVATE to sim/*.cc: range-checked reads on top of the core JSON reader
// (core/json_reader.h), shared by the sensor preset, lens, colour camera, stereo matcher
// and BOP readers. Every failure is a JsonError "SOURCE: /json/path: constraint".
//
//   const Json j = ParseJsonObjectText(text, "zed_2k.json");
//   JsonObject o(JsonCursor{&j, "zed_2k.json", ""}, {"baseline_m"});
//   ReadNumber(o, "baseline_m", &p.baseline_m, 0, 10, /*lo_open=*/true);
#include <cstdint>
#include <initializer_list>
#include <string>

#include "core/json_reader.h"

namespace testbed {
namespace sim_json {

// ParseJsonText of a text that must hold one JSON object.
Json ParseJsonObjectText(const std::string& text, const std::string& source);

// A finite number in [lo, hi] ((lo, hi] with lo_open).
double NumberIn(const JsonCursor& c, double lo, double hi, bool lo_open = false);
// A non-negative integer (up to 2^64 - 1).
std::uint64_t NonNegativeUInt64(const JsonCursor& c);

// The optional key `key` of `o`, when present, into *out (unchanged when absent).
void ReadNumber(const JsonObject& o, const char* key, double* out, double lo, double hi,
                bool lo_open = false);
void ReadNumber(const JsonObject& o, const char* key, double* out);  // any finite number
void ReadInt(const JsonObject& o, const char* key, int* out, int lo, int hi);
void ReadInt(const JsonObject& o, const char* key, int* out);  // any int
void ReadUInt64(const JsonObject& o, const char* key, std::uint64_t* out);
void ReadBool(const JsonObject& o, const char* key, bool* out);
void ReadString(const JsonObject& o, const char* key, std::string* out);

// Several optional keys at once: {{"key", &field}, ...} (any finite number / any int).
struct NumberField {
  const char* key;
  double* out;
};
struct IntField {
  const char* key;
  int* out;
};
void ReadNumbers(const JsonObject& o, std::initializer_list<NumberField> fields);
void ReadInts(const JsonObject& o, std::initializer_list<IntField> fields);

// An IsValid(&error) message "FIELD must ..." of the options read from object `o`, as a
// JsonError at o's path + "/FIELD" (FIELD = the message's first word when it is a key of
// the object's schema, i.e. contains no space and is not "need"; else at o's path).
[[noreturn]] void FailInvalid(const JsonCursor& o, const std::string& is_valid_error);

}  // namespace sim_json
}  // namespace testbed
