// Parameter-optimisation helpers (see optimizer.h).
#include "tools/loop/optimizer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "eval/report_optimize.h"
#include "eval/sweep.h"
#include "tools/loop/files.h"
#include "tools/loop/text_table.h"
#include "eval/score_registry.h"

namespace testbed {
namespace {

using nlohmann::json;

std::string Trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  const auto b = s.find_last_not_of(" \t\r\n");
  return s.substr(a, b - a + 1);
}

std::string SpecKeys(const DetectorInfo& info) {
  std::string s;
  for (const ParamSpec& p : info.params) s += (s.empty() ? "" : ", ") + p.key;
  return s.empty() ? "none" : s;
}

const ParamSpec* FindSpec(const DetectorInfo& info, const std::string& key) {
  for (const ParamSpec& p : info.params) {
    if (p.key == key) return &p;
  }
  return nullptr;
}

// 12 significant digits: 0.02 * 0.85 is 0.017, not 0.016999999999999998.
double Round12(double v) {
  if (v == 0 || !std::isfinite(v)) return v;
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.12g", v);
  return std::strtod(buf, nullptr);
}

double Clamp(double v, const ParamSpec& s) { return std::min(std::max(v, s.min), s.max); }

bool DefaultFrozen(const std::string& key) {
  if (key == "seed" || key == "cache") return true;
  const std::string sfx = "_seed";
  return key.size() > sfx.size() && key.compare(key.size() - sfx.size(), sfx.size(), sfx) == 0;
}

json TypedValue(const std::string& token, const ParamSpec* spec, const std::string& where) {
  const std::string t = Trim(token);
  auto number = [&]() -> double {
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(t, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (t.empty() || used != t.size()) throw std::invalid_argument(where + ": '" + t + "' is not a number");
    return v;
  };
  if (!spec) {
    // Not a declared key: JSON when it parses (numbers, true, false), else a string.
    try {
      return json::parse(t);
    } catch (const json::exception&) {
      return t;
    }
  }
  switch (spec->type) {
    case ParamSpec::Type::kInt: {
      const double v = number();
      if (std::floor(v) != v) throw std::invalid_argument(where + ": '" + t + "' is not an integer");
      return static_cast<long long>(v);
    }
    case ParamSpec::Type::kNumber: return number();
    case ParamSpec::Type::kBool:
      if (t == "true" || t == "1") return true;
      if (t == "false" || t == "0") return false;
      throw std::invalid_argument(where + ": '" + t + "' is not a bool (true, false, 1, 0)");
    case ParamSpec::Type::kString: return t;
  }
  return t;
}

std::string CellJson(const json& j) {
  std::string s = j.dump();
  if (s.size() > 90) s = s.substr(0, 87) + "...";
  return s;
}

}  // namespace

json DefaultParamsJson(const DetectorInfo& info) {
  json j = json::object();
  for (const ParamSpec& s : info.params) {
    std::visit([&](const auto& v) { j[s.key] = v; }, s.default_value);
  }
  return j;
}

std::string CanonicalQueuedParams(const std::string& detector, const std::string& params_text,
                                  std::string* invalid_reason, const std::string& what) {
  const std::string text = Trim(params_text).empty() ? "{}" : params_text;
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw std::invalid_argument(what + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw std::invalid_argument(what + ": expected a JSON object of parameters, got " + CellJson(j));
  if (invalid_reason) invalid_reason->clear();
  try {
    return ParseDetectorParams(detector, j.dump()).CanonicalJson();
  } catch (const std::invalid_argument& e) {
    if (invalid_reason) *invalid_reason = e.what();
    return CanonicalJson(j.dump(), what);
  }
}

std::string ValidityProblem(const std::string& detector, const std::string& params_json) {
  try {
    const DetectorInfo& info = FindDetector(detector);
    ParseDetectorParams(detector, params_json);
    switch (info.kind) {
      case DetectorInfo::Kind::kPipeline: MakeDetector(detector, params_json); break;
      case DetectorInfo::Kind::kReference:
        MakeReferenceDetector(detector, params_json, std::make_shared<GroundTruthOracle>());
        break;
      case DetectorInfo::Kind::kExternal: break;  // a program: its params are all there is to check
    }
    return "";
  } catch (const std::exception& e) {
    std::string m = e.what();
    for (char& c : m) {
      if (c == '\n') c = ' ';
    }
    return m.empty() ? "rejected by the detector" : m;
  }
}

std::string ReadParamsArg(const std::string& arg) {
  const std::string t = Trim(arg);
  if (!t.empty() && t[0] == '{') return t;
  std::ifstream in(arg, std::ios::binary);
  if (!in) throw std::invalid_argument("--params " + arg + ": cannot read (give a file or a JSON object)");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

ParamGridAxis ParseParamGridAxis(const std::string& arg, const DetectorInfo& info) {
  const std::string where = "--grid '" + arg + "'";
  const auto eq = arg.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 >= arg.size()) {
    throw std::invalid_argument(where + ": expected KEY=a:b:step or KEY=v1,v2,...");
  }
  ParamGridAxis a;
  a.key = Trim(arg.substr(0, eq));
  const ParamSpec* spec = FindSpec(info, a.key);
  if (!spec) {
    throw std::invalid_argument(where + ": '" + a.key + "' is not a parameter of detector '" + info.name +
                                "' (parameters: " + SpecKeys(info) + ")");
  }
  const std::string spec_text = arg.substr(eq + 1);
  const bool numeric = spec->type == ParamSpec::Type::kInt || spec->type == ParamSpec::Type::kNumber;
  if (numeric && spec_text.find(':') != std::string::npos) {
    SweepAxis s;
    try {
      s = ParseVary(arg);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(where + ": " + e.what());
    }
    for (double v : s.values) {
      a.values.push_back(spec->type == ParamSpec::Type::kInt ? json(std::llround(v)) : json(v));
    }
  } else {
    std::stringstream ss(spec_text);
    std::string tok;
    while (std::getline(ss, tok, ',')) a.values.push_back(TypedValue(tok, spec, where));
  }
  if (a.values.empty()) throw std::invalid_argument(where + ": no values");
  return a;
}

std::vector<json> ExpandParamGrid(const std::vector<json>& bases, const std::vector<ParamGridAxis>& axes) {
  std::vector<json> out;
  for (const json& b : bases) {
    std::vector<json> sets = {b};
    for (const ParamGridAxis& a : axes) {
      std::vector<json> next;
      for (const json& s : sets) {
        for (const json& v : a.values) {
          json n = s;
          n[a.key] = v;
          next.push_back(n);
        }
      }
      sets = std::move(next);
    }
    out.insert(out.end(), sets.begin(), sets.end());
  }
  if (out.size() > 1000000) throw std::invalid_argument("--grid: more than 1e6 parameter sets");
  return out;
}

std::vector<json> Neighbours(const json& params, const DetectorInfo& info, const NeighbourOptions& o) {
  std::vector<json> out;
  for (const ParamSpec& s : info.params) {
    if (!params.contains(s.key)) continue;
    if (!o.only.empty() ? !o.only.count(s.key) : (DefaultFrozen(s.key) || o.frozen.count(s.key))) continue;
    const json& v = params[s.key];
    std::vector<json> values;
    switch (s.type) {
      case ParamSpec::Type::kInt: {
        if (!v.is_number()) break;
        const long long x = std::llround(v.get<double>());
        std::vector<double> c = {static_cast<double>(x - 1)};
        if (std::llabs(x) >= o.int_factor_from) c.push_back(std::round(x / o.int_factor));
        c.push_back(static_cast<double>(x + 1));
        if (std::llabs(x) >= o.int_factor_from) c.push_back(std::round(x * o.int_factor));
        for (double y : c) {
          const long long z = std::llround(Clamp(y, s));
          if (z == x) continue;
          const json jz = z;
          if (std::find(values.begin(), values.end(), jz) == values.end()) values.push_back(jz);
        }
        break;
      }
      case ParamSpec::Type::kNumber: {
        if (!v.is_number()) break;
        const double x = v.get<double>();
        if (x == 0) break;
        for (double f : {1 - o.real_step, 1 + o.real_step}) {
          const double y = Round12(Clamp(Round12(x * f), s));
          if (y == x) continue;
          const json jy = y;
          if (std::find(values.begin(), values.end(), jy) == values.end()) values.push_back(jy);
        }
        break;
      }
      case ParamSpec::Type::kBool:
        if (v.is_boolean()) values.push_back(!v.get<bool>());
        break;
      case ParamSpec::Type::kString: {
        auto it = o.candidates.find(s.key);
        if (it == o.candidates.end() || !v.is_string()) break;
        for (const std::string& c : it->second) {
          if (c != v.get<std::string>()) values.push_back(c);
        }
        break;
      }
    }
    for (const json& nv : values) {
      json n = params;
      n[s.key] = nv;
      out.push_back(n);
    }
  }
  return out;
}

void ParseCandidates(const std::string& arg, std::map<std::string, std::vector<std::string>>* out) {
  const auto eq = arg.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw std::invalid_argument("--candidates '" + arg + "': expected KEY=v1,v2,...");
  }
  std::vector<std::string>& v = (*out)[Trim(arg.substr(0, eq))];
  std::stringstream ss(arg.substr(eq + 1));
  std::string tok;
  while (std::getline(ss, tok, ',')) {
    if (!Trim(tok).empty()) v.push_back(Trim(tok));
  }
  if (v.empty()) throw std::invalid_argument("--candidates '" + arg + "': no values");
}


void CheckObjectiveName(const std::string& key) {
  const std::vector<std::string> names = ObjectiveScoreKeys();
  if (std::find(names.begin(), names.end(), key) != names.end()) return;
  if (key.rfind("detector_stats.", 0) == 0 || key.rfind("breakdowns.", 0) == 0) return;
  std::string list;
  for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
  throw std::invalid_argument("--score " + key + ": not a score of SCORES.json (scores: " + list +
                              "; or a flattened detector_stats.* / breakdowns.* key)");
}

json ParamSetsJson(const std::vector<ParamSet>& sets) {
  json out = json::array();
  std::map<std::string, json> defaults;
  for (const ParamSet& p : sets) {
    if (!defaults.count(p.detector)) {
      try {
        defaults[p.detector] = DefaultParamsJson(FindDetector(p.detector));
      } catch (const std::exception&) {
        defaults[p.detector] = json::object();
      }
    }
    json params;
    try {
      params = json::parse(p.params_json);
    } catch (const json::exception&) {
      params = p.params_json;
    }
    out.push_back({{"id", p.id},
                   {"study", p.study.empty() ? json() : json(p.study)},
                   {"detector", p.detector},
                   {"status", ParamStatusName(p.status)},
                   {"objective", p.objective ? json(*p.objective) : json()},
                   {"params_diff", ParamsDiff(params, defaults[p.detector])},
                   {"params", params},
                   {"run_id", p.run_id ? json(*p.run_id) : json()},
                   {"note", p.note.empty() ? json() : json(p.note)},
                   {"hash", p.hash},
                   {"created_utc", p.created_utc},
                   {"updated_utc", p.updated_utc}});
  }
  return out;
}

void PrintParamSetTable(const std::vector<ParamSet>& sets, const std::string& objective_label, bool show_study,
                        std::ostream& out) {
  const json rows_json = ParamSetsJson(sets);
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> header = {"id"};
  if (show_study) header.push_back("study");
  for (const char* h : {"detector", "status"}) header.push_back(h);
  header.push_back(objective_label.empty() ? "objective" : objective_label);
  for (const char* h : {"params (differing from the defaults)", "run", "note"}) header.push_back(h);
  rows.push_back(header);
  for (const json& r : rows_json) {
    std::vector<std::string> row = {std::to_string(r["id"].get<std::int64_t>())};
    if (show_study) row.push_back(r["study"].is_null() ? "-" : r["study"].get<std::string>());
    row.push_back(r["detector"].get<std::string>());
    row.push_back(r["status"].get<std::string>());
    if (r["objective"].is_null()) {
      row.push_back("-");
    } else {
      char b[32];
      std::snprintf(b, sizeof(b), "%.4f", r["objective"].get<double>());
      row.push_back(b);
    }
    row.push_back(r["params_diff"].empty() ? "(defaults)" : CellJson(r["params_diff"]));
    row.push_back(r["run_id"].is_null() ? "-" : std::to_string(r["run_id"].get<std::int64_t>()));
    row.push_back(r["note"].is_null() ? "" : r["note"].get<std::string>());
    rows.push_back(row);
  }
  PrintTextTable(rows, out);
}

}  // namespace testbed
