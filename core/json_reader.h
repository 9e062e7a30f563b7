#pragma once
// The one strict JSON reader of the testbed: every file format (scenes, presets, sensors,
// experiments, BOP files, manifests, the experiment database's documents) reads through
// it, so every bad value is reported the same way. Include it from .cc files only: it
// pulls in nlohmann/json, which public headers of the other modules keep out.
//
// Every failure throws JsonError "SOURCE: /json/pointer: constraint" (malformed text:
// "SOURCE:LINE:COL: malformed JSON: ...").
//
//   nlohmann::json j = ParseJsonText(text, "tabletop.json");   // line:col on bad syntax
//   JsonObject root(JsonCursor{&j, "tabletop.json", ""}, {"name", "instances"});
//   std::string name = root.Optional("name") ? root.Optional("name")->String() : "";
//   root.Required("instances").Array();
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/json_error.h"

namespace testbed {


using Json = nlohmann::ordered_json;  // keeps key order when writing

// Parses text; throws JsonError "SOURCE:LINE:COL: malformed JSON: ..." on bad syntax
// and "SOURCE: /path/key: duplicate key" on a key given twice in one object.
Json ParseJsonText(const std::string& text, const std::string& source);

// Text of a number that reads back exactly (max_digits10: "0.5", "3", "0.10000000000000001")
// and "an integer" / "a string" / ...
// for messages.
std::string JsonNumberText(double v);
std::string JsonTypeName(const Json& j);

// JSON pointer escaping of one reference token ("~" -> "~0", "/" -> "~1").
std::string EscapePointerToken(const std::string& key);

// Pretty print with `indent` spaces per level; arrays of scalars stay on one line.
std::string PrettyDump(const Json& j, int indent = 2);

// Shortest decimal value that reads back as the same float (for readable files).
double ReadableFloat(float f);

// A position in a parsed document: the value, the file it came from and its path.
struct JsonCursor {
  const Json* value = nullptr;
  std::string source;
  std::string path;  // JSON pointer; "" is the root

  [[noreturn]] void Fail(const std::string& constraint) const;
  JsonCursor At(std::size_t index) const;    // requires an array
  JsonCursor Key(const std::string& key) const;  // requires an object with the key

  bool IsNumber() const { return value->is_number(); }
  bool IsString() const { return value->is_string(); }
  bool IsArray() const { return value->is_array(); }
  bool IsObject() const { return value->is_object(); }

  double Double() const;                 // any finite number
  double PositiveDouble() const;         // > 0
  double NonNegativeDouble() const;      // >= 0
  int Int() const;                       // integer (no fraction), fits int
  int IntIn(int lo, int hi) const;       // integer in [lo, hi] ("must be in [lo, hi], got v")
  bool Bool() const;
  std::string String() const;
  std::size_t ArraySize() const;         // requires an array
  // Array of exactly n finite numbers.
  std::vector<double> Doubles(std::size_t n) const;
  Eigen::Vector3d Vec3() const;
  Eigen::Vector3f Color() const;  // 3 numbers in [0, 1]
};

// A JSON object whose keys are checked against an allowed list at construction.
class JsonObject {
 public:
  JsonObject(const JsonCursor& cursor, std::initializer_list<const char*> allowed);
  bool Has(const std::string& key) const;
  JsonCursor Required(const std::string& key) const;
  std::optional<JsonCursor> Optional(const std::string& key) const;
  const JsonCursor& cursor() const { return cursor_; }

 private:
  JsonCursor cursor_;
};

}  // namespace testbed
