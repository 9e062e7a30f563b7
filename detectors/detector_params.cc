#include "detectors/detector_params.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

namespace testbed {

ParamSpec ParamSpec::Number(std::string key, double def, std::string description, double min,
                            double max) {
  ParamSpec s;
  s.key = std::move(key);
  s.type = Type::kNumber;
  s.default_value = def;
  s.description = std::move(description);
  s.min = min;
  s.max = max;
  return s;
}
ParamSpec ParamSpec::Int(std::string key, long long def, std::string description, double min,
                         double max) {
  ParamSpec s = Number(std::move(key), 0, std::move(description), min, max);
  s.type = Type::kInt;
  s.default_value = def;
  return s;
}
ParamSpec ParamSpec::Bool(std::string key, bool def, std::string description) {
  ParamSpec s;
  s.key = std::move(key);
  s.type = Type::kBool;
  s.default_value = def;
  s.description = std::move(description);
  return s;
}
ParamSpec ParamSpec::String(std::string key, std::string def, std::string description,
                            bool required) {
  ParamSpec s;
  s.key = std::move(key);
  s.type = Type::kString;
  s.default_value = std::move(def);
  s.description = std::move(description);
  s.required = required;
  return s;
}

std::string ParamSpec::TypeName() const {
  switch (type) {
    case Type::kNumber: return "a number";
    case Type::kInt: return "an integer";
    case Type::kBool: return "a boolean";
    case Type::kString: return "a string";
  }
  return "?";
}

namespace {

std::string RangeText(const ParamSpec& s) {
  std::ostringstream os;
  const bool lo = std::isfinite(s.min), hi = std::isfinite(s.max);
  if (lo && hi) os << "in [" << s.min << ", " << s.max << "]";
  else if (lo) os << ">= " << s.min;
  else if (hi) os << "<= " << s.max;
  return os.str();
}

[[noreturn]] void Fail(const std::string& det, const std::string& key, const std::string& what) {
  throw std::invalid_argument("detector '" + det + "': parameter '" + key + "': " + what);
}

}  // namespace

DetectorParams DetectorParams::Parse(const std::string& det, const std::vector<ParamSpec>& specs,
                                     const std::string& json_text) {
  nlohmann::json j = nlohmann::json::object();
  bool blank = json_text.find_first_not_of(" \t\r\n") == std::string::npos;
  if (!blank) {
    try {
      j = nlohmann::json::parse(json_text);
    } catch (const nlohmann::json::parse_error& e) {
      throw std::invalid_argument("detector '" + det + "': params are not valid JSON: " + e.what());
    }
  }
  if (!j.is_object()) {
    throw std::invalid_argument("detector '" + det + "': params must be a JSON object, got " +
                                std::string(j.type_name()));
  }
  std::map<std::string, const ParamSpec*> by_key;
  std::string known;
  for (const ParamSpec& s : specs) {
    by_key[s.key] = &s;
    known += (known.empty() ? "" : ", ") + s.key;
  }
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!by_key.count(it.key())) {
      Fail(det, it.key(), "unknown parameter (known: " + (known.empty() ? "none" : known) + ")");
    }
  }
  DetectorParams p;
  for (const ParamSpec& s : specs) {
    Value v = s.default_value;
    if (j.contains(s.key)) {
      const nlohmann::json& x = j.at(s.key);
      const std::string got = " (got " + x.dump() + ")";
      switch (s.type) {
        case ParamSpec::Type::kNumber:
          if (!x.is_number()) Fail(det, s.key, "expected " + s.TypeName() + got);
          v = x.get<double>();
          break;
        case ParamSpec::Type::kInt:
          if (!x.is_number_integer()) Fail(det, s.key, "expected " + s.TypeName() + got);
          v = x.get<long long>();
          break;
        case ParamSpec::Type::kBool:
          if (!x.is_boolean()) Fail(det, s.key, "expected " + s.TypeName() + got);
          v = x.get<bool>();
          break;
        case ParamSpec::Type::kString:
          if (!x.is_string()) Fail(det, s.key, "expected " + s.TypeName() + got);
          v = x.get<std::string>();
          break;
      }
      if (s.type == ParamSpec::Type::kNumber || s.type == ParamSpec::Type::kInt) {
        const double d = s.type == ParamSpec::Type::kNumber ? std::get<double>(v)
                                                            : static_cast<double>(std::get<long long>(v));
        if (!std::isfinite(d) || d < s.min || d > s.max) {
          Fail(det, s.key, "must be " + RangeText(s) + got);
        }
      }
    }
    if (s.type == ParamSpec::Type::kString && s.required && std::get<std::string>(v).empty()) {
      Fail(det, s.key, "required, a non-empty string");
    }
    p.values_[s.key] = std::move(v);
  }
  return p;
}

namespace {
template <typename T>
const T& Get(const std::map<std::string, DetectorParams::Value>& m, const std::string& key) {
  auto it = m.find(key);
  if (it == m.end()) throw std::out_of_range("detector parameter '" + key + "' is not declared");
  const T* v = std::get_if<T>(&it->second);
  if (!v) throw std::out_of_range("detector parameter '" + key + "' has another type");
  return *v;
}
}  // namespace

double DetectorParams::Number(const std::string& key) const { return Get<double>(values_, key); }
long long DetectorParams::Int(const std::string& key) const { return Get<long long>(values_, key); }
bool DetectorParams::Bool(const std::string& key) const { return Get<bool>(values_, key); }
const std::string& DetectorParams::String(const std::string& key) const {
  return Get<std::string>(values_, key);
}

std::string DetectorParams::CanonicalJson() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [k, v] : values_) {
    std::visit([&](const auto& x) { j[k] = x; }, v);
  }
  return j.dump();
}

std::string DescribeParams(const std::vector<ParamSpec>& specs) {
  std::ostringstream os;
  for (const ParamSpec& s : specs) {
    os << "  " << s.key << " (" << s.TypeName().substr(s.TypeName().find(' ') + 1) << ", default ";
    std::visit([&](const auto& x) { os << nlohmann::json(x).dump(); }, s.default_value);
    const std::string r = RangeText(s);
    if (!r.empty()) os << ", " << r;
    os << "): " << s.description << "\n";
  }
  return os.str();
}

}  // namespace testbed
