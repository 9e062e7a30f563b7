#pragma once
// Detector parameters: a JSON object validated against the detector's declared
// ParamSpecs when it is loaded (unknown key, wrong type or out-of-range value throws
// std::invalid_argument "detector 'NAME': parameter 'KEY': CONSTRAINT (got VALUE)").
// Missing keys take the spec's default. JSON stays inside detector_params.cc: a
// detector reads typed values.
//
//   static const std::vector<ParamSpec> kSpecs = {
//       ParamSpec::Number("rot_noise_deg", 0, "rotation noise per axis, degrees", 0),
//       ParamSpec::Int("seed", 0, "random seed")};
//   DetectorParams p = DetectorParams::Parse("gt-perturbed", kSpecs, R"({"seed": 3})");
//   double sigma = p.Number("rot_noise_deg");
#include <limits>
#include <map>
#include <string>
#include <variant>
#include <vector>

namespace testbed {

struct ParamSpec {
  enum class Type { kNumber, kInt, kBool, kString };
  std::string key;
  Type type = Type::kNumber;
  std::variant<double, long long, bool, std::string> default_value = 0.0;
  std::string description;
  double min = -std::numeric_limits<double>::infinity();  // numbers and ints, inclusive
  double max = std::numeric_limits<double>::infinity();
  bool required = false;  // strings: must be given and non-empty

  static ParamSpec Number(std::string key, double def, std::string description,
                          double min = -std::numeric_limits<double>::infinity(),
                          double max = std::numeric_limits<double>::infinity());
  static ParamSpec Int(std::string key, long long def, std::string description,
                       double min = -std::numeric_limits<double>::infinity(),
                       double max = std::numeric_limits<double>::infinity());
  static ParamSpec Bool(std::string key, bool def, std::string description);
  static ParamSpec String(std::string key, std::string def, std::string description,
                          bool required = false);
  std::string TypeName() const;
};

class DetectorParams {
 public:
  using Value = std::variant<double, long long, bool, std::string>;
  DetectorParams() = default;

  // `json_text` empty or "{}" gives all defaults. Throws std::invalid_argument naming
  // the detector, the key and the constraint.
  static DetectorParams Parse(const std::string& detector_name, const std::vector<ParamSpec>& specs,
                              const std::string& json_text);

  // Typed access; throws std::out_of_range for a key the specs do not declare.
  double Number(const std::string& key) const;
  long long Int(const std::string& key) const;
  bool Bool(const std::string& key) const;
  const std::string& String(const std::string& key) const;

  // Every parameter (defaults included) as a JSON object with sorted keys, compact:
  // the canonical form for caches, bench.json and the experiment database.
  std::string CanonicalJson() const;

 private:
  std::map<std::string, Value> values_;
};

// Help text for a list of specs: "  key (type, default D, [min, max]): description".
std::string DescribeParams(const std::vector<ParamSpec>& specs);

}  // namespace testbed
