#include "core/json_reader.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <set>
#include <sstream>

namespace testbed {

JsonError::JsonError(const std::string& source, const std::string& json_path,
                     const std::string& constraint)
    : std::runtime_error(source + ": " + (json_path.empty() ? "" : json_path + ": ") +
                         constraint),
      source_(source),
      json_path_(json_path) {}

JsonError::JsonError(const std::string& source, int line, int column,
                     const std::string& constraint)
    : std::runtime_error(source + ":" + std::to_string(line) + ":" + std::to_string(column) +
                         ": malformed JSON: " + constraint),
      source_(source),
      line_(line),
      column_(column) {}

std::string JsonNumberText(double v) {
  std::ostringstream os;
  os.precision(std::numeric_limits<double>::max_digits10);
  os << v;
  return os.str();
}

std::string JsonTypeName(const Json& j) {
  if (j.is_number_integer() || j.is_number_unsigned()) return "an integer";
  if (j.is_number_float()) return "a number";
  return std::string(j.is_object() ? "an object" : j.is_array() ? "an array" : "a ") +
         (j.is_object() || j.is_array() ? "" : j.type_name());
}

namespace {

// Line and column (1-based) of 0-based byte offset `pos` in `text`.
void LineColumn(const std::string& text, std::size_t pos, int* line, int* column) {
  pos = std::min(pos, text.size());
  int l = 1;
  std::size_t line_start = 0;
  for (std::size_t i = 0; i < pos; ++i) {
    if (text[i] == '\n') {
      ++l;
      line_start = i + 1;
    }
  }
  *line = l;
  *column = static_cast<int>(pos - line_start) + 1;
}

// Removes nlohmann's "[json.exception.parse_error.101] parse error at line 1, column 5: "
std::string StripNlohmannPrefix(const std::string& what) {
  std::size_t p = what.find("column ");
  if (p != std::string::npos) p = what.find(": ", p);
  if (p == std::string::npos) {
    p = what.find("] ");
    return p == std::string::npos ? what : what.substr(p + 2);
  }
  return what.substr(p + 2);
}

struct Frame {
  bool is_array = false;
  std::size_t next_index = 0;
  std::string last_key;
  std::string path;
  std::set<std::string> keys;
};

// Objects and arrays nest at most this deep in every file the testbed reads (deeper input
// is an error naming the path, before memory grows with the depth).
constexpr std::size_t kMaxJsonDepth = 64;

std::string ChildToken(std::vector<Frame>& stack) {
  Frame& parent = stack.back();
  if (parent.is_array) return std::to_string(parent.next_index++);
  return EscapePointerToken(parent.last_key);
}

}  // namespace

std::string EscapePointerToken(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

namespace {
void PrettyDumpTo(const Json& j, int indent, int level, std::string* out) {
  const std::string pad(static_cast<std::size_t>(indent) * (level + 1), ' ');
  const std::string close_pad(static_cast<std::size_t>(indent) * level, ' ');
  if (j.is_object() && !j.empty()) {
    *out += "{\n";
    bool first = true;
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (!first) *out += ",\n";
      first = false;
      *out += pad + Json(it.key()).dump() + ": ";
      PrettyDumpTo(it.value(), indent, level + 1, out);
    }
    *out += "\n" + close_pad + "}";
  } else if (j.is_array() && !j.empty()) {
    const bool scalars = std::none_of(j.begin(), j.end(), [](const Json& e) {
      return e.is_structured();
    });
    if (scalars) {
      *out += "[";
      for (std::size_t i = 0; i < j.size(); ++i) *out += (i ? ", " : "") + j[i].dump();
      *out += "]";
      return;
    }
    *out += "[\n";
    for (std::size_t i = 0; i < j.size(); ++i) {
      if (i) *out += ",\n";
      *out += pad;
      PrettyDumpTo(j[i], indent, level + 1, out);
    }
    *out += "\n" + close_pad + "]";
  } else {
    *out += j.dump();
  }
}
}  // namespace

std::string PrettyDump(const Json& j, int indent) {
  std::string out;
  PrettyDumpTo(j, indent, 0, &out);
  return out;
}

double ReadableFloat(float f) {
  if (!std::isfinite(f)) return f;
  char buf[64];
  for (int digits = 1; digits <= 9; ++digits) {
    std::snprintf(buf, sizeof(buf), "%.*g", digits, static_cast<double>(f));
    const double d = std::strtod(buf, nullptr);
    if (static_cast<float>(d) == f) return d;
  }
  return f;
}

Json ParseJsonText(const std::string& text, const std::string& source) {
  std::vector<Frame> stack;
  Json::parser_callback_t cb = [&](int /*depth*/, Json::parse_event_t event,
                                   Json& parsed) -> bool {
    using E = Json::parse_event_t;
    switch (event) {
      case E::object_start:
      case E::array_start: {
        if (stack.size() >= kMaxJsonDepth) {
          throw JsonError(source, stack.back().path + "/" + ChildToken(stack),
                          "nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
        }
        Frame f;
        f.is_array = event == E::array_start;
        f.path = stack.empty() ? std::string() : stack.back().path + "/" + ChildToken(stack);
        stack.push_back(std::move(f));
        break;
      }
      case E::object_end:
      case E::array_end:
        if (!stack.empty()) stack.pop_back();
        break;
      case E::key: {
        Frame& f = stack.back();
        f.last_key = parsed.get<std::string>();
        if (!f.keys.insert(f.last_key).second) {
          throw JsonError(source, f.path + "/" + EscapePointerToken(f.last_key),
                           "duplicate key");
        }
        break;
      }
      case E::value:
        if (!stack.empty() && stack.back().is_array) ++stack.back().next_index;
        break;
    }
    return true;
  };
  try {
    return Json::parse(text, cb, /*allow_exceptions=*/true, /*ignore_comments=*/false);
  } catch (const Json::parse_error& e) {
    int line = 0, column = 0;
    LineColumn(text, e.byte > 0 ? e.byte - 1 : 0, &line, &column);
    throw JsonError(source, line, column, StripNlohmannPrefix(e.what()));
  } catch (const Json::out_of_range& e) {  // a number beyond a double (1e400)
    const std::string where = stack.empty() ? "/" : stack.back().path + "/" + ChildToken(stack);
    throw JsonError(source, where, "number out of the range of a double");
  }
}

// ---------------------------------------------------------------------------- cursor

void JsonCursor::Fail(const std::string& constraint) const {
  throw JsonError(source, path.empty() ? "/" : path, constraint);
}

JsonCursor JsonCursor::At(std::size_t index) const {
  if (!value->is_array()) Fail("must be an array, got " + JsonTypeName(*value));
  if (index >= value->size()) Fail("index " + std::to_string(index) + " out of range");
  return JsonCursor{&(*value)[index], source, path + "/" + std::to_string(index)};
}

JsonCursor JsonCursor::Key(const std::string& key) const {
  if (!value->is_object()) Fail("must be an object, got " + JsonTypeName(*value));
  auto it = value->find(key);
  const std::string child = path + "/" + EscapePointerToken(key);
  if (it == value->end()) throw JsonError(source, child, "required key missing");
  return JsonCursor{&*it, source, child};
}

double JsonCursor::Double() const {
  if (!value->is_number()) Fail("must be a number, got " + JsonTypeName(*value));
  const double v = value->get<double>();
  if (!std::isfinite(v)) Fail("must be finite");
  return v;
}

double JsonCursor::PositiveDouble() const {
  const double v = Double();
  if (!(v > 0)) Fail("must be > 0, got " + JsonNumberText(v));
  return v;
}

double JsonCursor::NonNegativeDouble() const {
  const double v = Double();
  if (v < 0) Fail("must be >= 0, got " + JsonNumberText(v));
  return v;
}

int JsonCursor::Int() const {
  if (value->is_number_unsigned()) {
    const auto u = value->get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(std::numeric_limits<int>::max())) {
      Fail("integer out of range, got " + std::to_string(u));
    }
    return static_cast<int>(u);
  }
  if (value->is_number_integer()) {
    const auto i = value->get<std::int64_t>();
    if (i > std::numeric_limits<int>::max() || i < std::numeric_limits<int>::min()) {
      Fail("integer out of range, got " + std::to_string(i));
    }
    return static_cast<int>(i);
  }
  if (value->is_number_float()) Fail("must be an integer, got " + JsonNumberText(value->get<double>()));
  Fail("must be an integer, got " + JsonTypeName(*value));
}

int JsonCursor::IntIn(int lo, int hi) const {
  const int v = Int();
  if (v < lo || v > hi) {
    Fail("must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
         std::to_string(v));
  }
  return v;
}

bool JsonCursor::Bool() const {
  if (!value->is_boolean()) Fail("must be true or false, got " + JsonTypeName(*value));
  return value->get<bool>();
}

std::string JsonCursor::String() const {
  if (!value->is_string()) Fail("must be a string, got " + JsonTypeName(*value));
  return value->get<std::string>();
}

std::size_t JsonCursor::ArraySize() const {
  if (!value->is_array()) Fail("must be an array, got " + JsonTypeName(*value));
  return value->size();
}

std::vector<double> JsonCursor::Doubles(std::size_t n) const {
  if (!value->is_array() || value->size() != n) {
    Fail("must be an array of " + std::to_string(n) + " numbers, got " +
         (value->is_array() ? "an array of " + std::to_string(value->size())
                            : JsonTypeName(*value)));
  }
  std::vector<double> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = At(i).Double();
  return out;
}

Eigen::Vector3d JsonCursor::Vec3() const {
  const std::vector<double> v = Doubles(3);
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

Eigen::Vector3f JsonCursor::Color() const {
  const std::vector<double> v = Doubles(3);
  for (int i = 0; i < 3; ++i) {
    if (v[i] < 0 || v[i] > 1) At(i).Fail("colour channel must be in [0, 1], got " + JsonNumberText(v[i]));
  }
  return Eigen::Vector3f(static_cast<float>(v[0]), static_cast<float>(v[1]),
                         static_cast<float>(v[2]));
}

JsonObject::JsonObject(const JsonCursor& cursor, std::initializer_list<const char*> allowed)
    : cursor_(cursor) {
  if (!cursor.value->is_object()) {
    cursor.Fail("must be an object, got " + JsonTypeName(*cursor.value));
  }
  for (auto it = cursor.value->begin(); it != cursor.value->end(); ++it) {
    bool ok = false;
    for (const char* a : allowed) ok = ok || it.key() == a;
    if (!ok) {
      std::string list;
      for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
      throw JsonError(cursor.source, cursor.path + "/" + EscapePointerToken(it.key()),
                       "unknown key (allowed: " + list + ")");
    }
  }
}

bool JsonObject::Has(const std::string& key) const { return cursor_.value->contains(key); }

JsonCursor JsonObject::Required(const std::string& key) const { return cursor_.Key(key); }

std::optional<JsonCursor> JsonObject::Optional(const std::string& key) const {
  if (!Has(key)) return std::nullopt;
  return cursor_.Key(key);
}

}  // namespace testbed
