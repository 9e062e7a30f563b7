// A paper's experiment (see experiment.h): the parser on the core strict reader, then the
// runner as passes: arm x run (kept or run) -> pooled per arm -> ratios -> experiment.json.
#include "tools/loop/experiment.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <regex>
#include <set>
#include <sstream>

#include "core/asset_paths.h"
#include "core/json_reader.h"
#include "core/sha1.h"
#include "detectors/detector.h"
#include "eval/experiment_db.h"
#include "eval/report.h"
#include "eval/report_experiment.h"
#include "models/model_library.h"
#include "sim/sensor.h"
#include "tools/loop/closed_loop.h"
#include "tools/loop/files.h"
#include "tools/loop/optimizer.h"
#include "tools/loop/timing.h"
#include "tools/progress.h"

namespace testbed {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

// ---------------------------------------------------------------------------- parser

// The strict JSON value as nlohmann's sorted json (what the runs and experiment.json hold).
json Sorted(const Json& j) { return json::parse(j.dump()); }

std::string StringOr(const JsonObject& o, const std::string& key, const std::string& def) {
  const auto v = o.Optional(key);
  return v ? v->String() : def;
}

// An integer in [lo, hi] (64 bits: seeds).
long long IntIn(const JsonCursor& c, long long lo, long long hi) {
  if (!c.value->is_number_integer() && !c.value->is_number_unsigned()) {
    if (c.value->is_number_float()) c.Fail("must be an integer, got " + JsonNumberText(c.value->get<double>()));
    c.Fail("must be an integer, got " + JsonTypeName(*c.value));
  }
  const long long x = c.value->get<long long>();
  if (x < lo || x > hi) c.Fail(std::to_string(x) + " is outside [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return x;
}
long long IntOr(const JsonObject& o, const std::string& key, long long def, long long lo, long long hi) {
  const auto v = o.Optional(key);
  return v ? IntIn(*v, lo, hi) : def;
}

// An object value taken whole ({} when absent).
json ObjectOr(const JsonObject& o, const std::string& key) {
  const auto v = o.Optional(key);
  if (!v) return json::object();
  if (!v->IsObject()) v->Fail("must be an object, got " + JsonTypeName(*v->value));
  return Sorted(*v->value);
}

// An error at OBJECT/key, whether the key is given or inherited (an arm's params, sensor).
[[noreturn]] void FailAt(const JsonObject& o, const std::string& key, const std::string& constraint) {
  throw JsonError(o.cursor().source, o.cursor().path + "/" + EscapePointerToken(key), constraint);
}

json PresetJson(const std::string& name, std::string* source) {
  const ScenePreset p = FindPreset(name);
  *source = p.source;
  try {
    return json::parse(ReadTextFile(p.source));
  } catch (const json::exception& e) {
    throw std::runtime_error(p.source + ": not valid JSON: " + e.what());
  }
}

// The top-level scalars of the experiment; returns the defaults arms inherit.
struct ArmDefaults {
  std::string preset, sensor;
  json params;
  int scenes = 1;
};
ArmDefaults ParseHeader(const JsonObject& top, Experiment& x) {
  x.name = top.Required("name").String();
  x.title = StringOr(top, "title", x.name);
  x.paper = StringOr(top, "paper", "");
  x.section = StringOr(top, "section", "");
  x.description = StringOr(top, "description", "");
  x.claim = StringOr(top, "claim", "");
  x.detector = top.Required("detector").String();
  ArmDefaults d;
  d.preset = top.Required("preset").String();
  d.params = ObjectOr(top, "params");
  d.sensor = StringOr(top, "sensor", "");
  d.scenes = static_cast<int>(IntOr(top, "scenes", 1, 1, 1000000));
  x.seed = static_cast<std::uint64_t>(IntOr(top, "seed", 0, 0, 9000000000000000LL));
  x.runs = static_cast<int>(IntOr(top, "runs", 1, 1, 10000));
  x.repeat = StringOr(top, "repeat", "scenes");
  if (x.repeat != "scenes" && x.repeat != "detector_seed") {
    top.Required("repeat").Fail("\"" + x.repeat + "\": expected scenes or detector_seed");
  }
  if (const auto v = top.Optional("vsd")) x.vsd = v->Bool();
  const DetectorInfo& info = FindDetector(x.detector);
  if (x.repeat == "detector_seed" &&
      std::none_of(info.params.begin(), info.params.end(), [](const ParamSpec& s) { return s.key == "seed"; })) {
    top.Required("repeat").Fail("detector_seed needs a detector with a 'seed' parameter; " + x.detector + " has none");
  }
  return d;
}

void ParseColumns(const JsonObject& top, Experiment& x) {
  const JsonCursor cols = top.Required("columns");
  const std::size_t n = cols.ArraySize();
  if (n == 0) cols.Fail("needs at least one column");
  for (std::size_t i = 0; i < n; ++i) {
    const JsonObject f(cols.At(i), {"key", "label", "format", "missing"});
    ExperimentColumn c;
    c.key = f.Required("key").String();
    c.label = StringOr(f, "label", c.key);
    c.format = StringOr(f, "format", "number");
    if (const auto m = f.Optional("missing")) c.missing = m->Double();
    if (!IsExperimentFormat(c.format)) {
      f.Required("format").Fail("\"" + c.format + "\": expected percent, number, seconds, millimetres or count");
    }
    x.columns.push_back(c);
  }
}

ExperimentArm ParseArm(const JsonObject& f, const ArmDefaults& d, const std::string& detector, std::set<std::string>& ids) {
  static const std::regex id_re("[a-z0-9_-]+");
  ExperimentArm a;
  a.id = f.Required("id").String();
  if (!std::regex_match(a.id, id_re)) f.Required("id").Fail("\"" + a.id + "\": use lower-case letters, digits, _ and -");
  if (!ids.insert(a.id).second) f.Required("id").Fail("\"" + a.id + "\" is used twice");
  a.label = StringOr(f, "label", a.id);
  a.preset_json = PresetJson(StringOr(f, "preset", d.preset), &a.preset_source);
  a.preset_json.merge_patch(ObjectOr(f, "scene"));
  try {
    a.preset = ParsePreset(a.preset_json.dump(), a.preset_source);
  } catch (const std::exception& e) {
    FailAt(f, "scene", std::string("the patched preset is invalid: ") + e.what());
  }
  a.detector = StringOr(f, "detector", detector);
  try {
    FindDetector(a.detector);
  } catch (const std::exception& e) {
    FailAt(f, "detector", e.what());
  }
  a.params = a.detector == detector ? d.params : json::object();
  a.params.merge_patch(ObjectOr(f, "params"));
  a.sensor = StringOr(f, "sensor", d.sensor);
  a.scenes = static_cast<int>(IntOr(f, "scenes", d.scenes, 1, 1000000));
  if (const auto v = f.Optional("seed")) a.seed = static_cast<std::uint64_t>(IntIn(*v, 0, 9000000000000000LL));
  // The cheap validity test: the parameters parse and the detector can be made.
  if (const std::string problem = ValidityProblem(a.detector, a.params.dump()); !problem.empty()) {
    FailAt(f, "params", problem);
  }
  if (!a.sensor.empty()) {
    try {
      LoadSensorPreset(a.sensor);
    } catch (const std::exception& e) {
      FailAt(f, "sensor", e.what());
    }
  }
  return a;
}

void ParseArms(const JsonObject& top, const ArmDefaults& d, Experiment& x) {
  const JsonCursor arms = top.Required("arms");
  const std::size_t n = arms.ArraySize();
  if (n == 0) arms.Fail("needs at least one arm");
  std::set<std::string> ids;
  for (std::size_t i = 0; i < n; ++i) {
    const JsonObject f(arms.At(i), {"id", "label", "detector", "preset", "scene", "params", "sensor", "scenes", "seed"});
    x.arms.push_back(ParseArm(f, d, x.detector, ids));
  }
}

void ParseRatios(const JsonObject& top, Experiment& x) {
  const auto ratios = top.Optional("ratios");
  if (!ratios) return;
  std::set<std::string> ids;
  for (const ExperimentArm& a : x.arms) ids.insert(a.id);
  for (std::size_t i = 0; i < ratios->ArraySize(); ++i) {
    const JsonObject f(ratios->At(i), {"label", "key", "numerator", "denominator"});
    ExperimentRatio r;
    r.key = f.Required("key").String();
    r.numerator = f.Required("numerator").String();
    r.denominator = f.Required("denominator").String();
    r.label = StringOr(f, "label", r.numerator + " / " + r.denominator + " " + r.key);
    for (const char* which : {"numerator", "denominator"}) {
      const std::string& id = std::string(which) == "numerator" ? r.numerator : r.denominator;
      if (!ids.count(id)) f.Required(which).Fail("\"" + id + "\" is not an arm id");
    }
    x.ratios.push_back(r);
  }
}

// ---------------------------------------------------------------------------- runner

// SCORES.json value at a dotted path; nullopt when absent or not a number. A key that
// itself holds dots (the visibility bins "0.10-0.20") is matched by joining path parts:
// "breakdowns.visibility.0.10-0.20.recall".
std::optional<double> ValueAtParts(const json& at, const std::vector<std::string>& parts, std::size_t i) {
  if (i == parts.size()) {
    if (at.is_boolean()) return at.get<bool>() ? 1.0 : 0.0;
    if (!at.is_number()) return std::nullopt;
    return at.get<double>();
  }
  if (!at.is_object()) return std::nullopt;
  std::string key;
  for (std::size_t j = i; j < parts.size(); ++j) {
    key += (j > i ? "." : "") + parts[j];
    if (!at.contains(key)) continue;
    if (std::optional<double> v = ValueAtParts(at[key], parts, j + 1)) return v;
  }
  return std::nullopt;
}

std::optional<double> ValueAt(const json& scores, const std::string& dotted) {
  std::vector<std::string> parts;
  std::stringstream ss(dotted);
  std::string part;
  while (std::getline(ss, part, '.')) parts.push_back(part);
  return ValueAtParts(scores, parts, 0);
}

json Stats(const std::vector<double>& v) {
  if (v.empty()) return json{{"n", 0}};
  double mean = 0;
  for (double x : v) mean += x;
  mean /= static_cast<double>(v.size());
  double var = 0;
  for (double x : v) var += (x - mean) * (x - mean);
  const double sd = v.size() > 1 ? std::sqrt(var / static_cast<double>(v.size() - 1)) : 0.0;
  return json{{"n", v.size()},
              {"mean", mean},
              {"std", sd},
              {"min", *std::min_element(v.begin(), v.end())},
              {"max", *std::max_element(v.begin(), v.end())}};
}

std::string RunName(int k) {
  char run_name[32];
  std::snprintf(run_name, sizeof(run_name), "run_%02d", k);
  return run_name;
}

// What every run of the experiment shares.
struct RunContext {
  RunContext(const Experiment& experiment, const ExperimentRunOptions& options, fs::path db_file,
             const ModelLibrary& models, Progress& progress)
      : x(experiment), o(options), db(std::move(db_file)), library(models), bar(progress) {}
  const Experiment& x;
  const ExperimentRunOptions& o;
  fs::path db;
  const ModelLibrary& library;
  Progress& bar;
  std::map<std::string, fs::path> dataset_of;  // images key -> dataset folder
  std::vector<std::string> warnings;
  double runs_wall_s = 0;  // the closed-loop runs' own wall times (also of kept runs)
};

// The run's scores when its folder holds a finished run of the same key (resume).
std::optional<json> KeptRun(RunContext& c, const fs::path& run, const std::string& run_key,
                            const std::string& images_key, int scenes) {
  if (!fs::is_regular_file(run / "SCORES.json") || !fs::is_regular_file(run / "bench.json")) return std::nullopt;
  try {
    const json bench = json::parse(ReadTextFile(run / "bench.json"));
    if (bench.value("experiment_run_key", std::string()) != run_key) return std::nullopt;
    json scores = json::parse(ReadTextFile(run / "SCORES.json"));
    if (bench.contains("time_s") && bench["time_s"].contains("wall")) {
      c.runs_wall_s += bench["time_s"]["wall"].get<double>();
    }
    if (!bench.value("reused_dataset", false)) c.dataset_of.emplace(images_key, run / "dataset");
    c.bar.Tick(scenes);
    return scores;
  } catch (const json::exception&) {
    return std::nullopt;  // half-written or foreign: redo
  }
}

// Run k of arm a: kept, or run through the closed loop (on a shared dataset when one with
// the same images exists), recorded and reported. Returns its SCORES.json.
json RunArm(RunContext& c, const ExperimentArm& a, int k) {
  const Experiment& x = c.x;
  const std::uint64_t base_seed = a.seed.value_or(x.seed);
  const std::uint64_t run_seed = x.repeat == "scenes" ? base_seed + static_cast<std::uint64_t>(k) : base_seed;
  json params = a.params;
  if (x.repeat == "detector_seed") params["seed"] = params.value("seed", 0LL) + k;
  const std::string params_text = CanonicalJson(params.dump());
  const std::string images_key = Sha1Hex(CanonicalJson(a.preset_json.dump()) + "|" + a.sensor + "|" +
                                         std::to_string(a.scenes) + "|" + std::to_string(run_seed));
  const std::string run_key =
      Sha1Hex(images_key + "|" + a.detector + "|" + params_text + "|" + (x.vsd ? "vsd" : "novsd"));
  const fs::path run = c.o.out / a.id / RunName(k);
  if (std::optional<json> kept = KeptRun(c, run, run_key, images_key, a.scenes)) return *kept;
  if (fs::exists(run)) fs::remove_all(run);
  ClosedLoopOptions o;
  o.preset = a.preset;
  o.detector = a.detector;
  o.params_text = params_text;
  o.scenes = a.scenes;
  o.seed = run_seed;
  o.threads = c.o.threads;
  o.compute_vsd = x.vsd;
  o.kind = "experiment";
  o.library = &c.library;
  o.progress = &c.bar;
  if (!a.sensor.empty()) o.sensor = LoadSensorPreset(a.sensor);
  // An arm on the images of an earlier arm reads them; its sensor stays set, as the model
  // those images were sensed with, for what the run renders anew (background captures).
  if (auto it = c.dataset_of.find(images_key); it != c.dataset_of.end()) o.reuse_dataset = it->second;
  o.bench_extra = {{"experiment", x.name},
                   {"experiment_arm", a.id},
                   {"experiment_run", k},
                   {"experiment_run_key", run_key},
                   {"note", "experiment " + x.name + ", arm " + a.id + ", run " + std::to_string(k)}};
  const ClosedLoopResult r = RunClosedLoop(o, run);
  for (const std::string& w : r.warnings) c.warnings.push_back(w);
  c.runs_wall_s += r.wall_s;
  if (o.reuse_dataset.empty()) c.dataset_of.emplace(images_key, run / "dataset");
  RecordRun(c.db, run);
  if (c.o.report) WriteReport(run);
  return r.scores;
}

// One arm's runs (the columns' values) and their statistics.
json PoolArm(const Experiment& x, const ExperimentArm& a, const std::vector<json>& all) {
  json arm = {{"id", a.id}, {"label", a.label}, {"detector", a.detector}, {"preset", a.preset.name}, {"params", a.params},
              {"scenes", a.scenes}, {"sensor", a.sensor}};
  if (a.seed) arm["seed"] = *a.seed;
  json runs_out = json::array();
  for (int k = 0; k < x.runs; ++k) {
    json values = json::object();
    for (const ExperimentColumn& c : x.columns) {
      if (auto v = ValueAt(all[static_cast<std::size_t>(k)], c.key)) {
        values[c.key] = *v;
      } else if (c.missing) {
        values[c.key] = *c.missing;
      }
    }
    runs_out.push_back({{"run", k}, {"dir", a.id + "/" + RunName(k)}, {"values", values}});
  }
  json stats = json::object();
  for (const ExperimentColumn& c : x.columns) {
    std::vector<double> v;
    for (const json& r : runs_out) {
      if (r["values"].contains(c.key)) v.push_back(r["values"][c.key].get<double>());
    }
    stats[c.key] = Stats(v);
  }
  arm["runs"] = runs_out;
  arm["stats"] = stats;
  return arm;
}

json RatiosJson(const Experiment& x, const json& summary) {
  json ratios_out = json::array();
  for (const ExperimentRatio& r : x.ratios) {
    const json& num = summary[r.numerator];
    const json& den = summary[r.denominator];
    json row = {{"label", r.label}, {"key", r.key}, {"numerator", r.numerator}, {"denominator", r.denominator}};
    if (num.contains(r.key) && den.contains(r.key) && num[r.key].contains("mean") && den[r.key].contains("mean") &&
        den[r.key]["mean"].get<double>() != 0) {
      row["value"] = num[r.key]["mean"].get<double>() / den[r.key]["mean"].get<double>();
    }
    ratios_out.push_back(row);
  }
  return ratios_out;
}

}  // namespace

fs::path ExperimentsDir() { return AssetsDir() / "experiments"; }

std::vector<fs::path> ExperimentFiles() {
  std::vector<fs::path> files;
  if (fs::is_directory(ExperimentsDir())) {
    for (const auto& e : fs::directory_iterator(ExperimentsDir())) {
      if (e.path().extension() == ".json") files.push_back(e.path());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

fs::path FindExperimentFile(const std::string& name) {
  const fs::path p = name;
  if (name.find('/') != std::string::npos || p.extension() == ".json" || fs::is_regular_file(p)) return p;
  const fs::path f = ExperimentsDir() / (name + ".json");
  if (fs::is_regular_file(f)) return f;
  std::string names;
  for (const fs::path& e : ExperimentFiles()) names += (names.empty() ? "" : ", ") + e.stem().string();
  throw std::invalid_argument("unknown experiment '" + name + "' (known: " + names + ")");
}

Experiment ParseExperiment(const fs::path& file) {
  Experiment x;
  x.file = file;
  const Json j = ParseJsonText(ReadTextFile(file), file.string());
  const JsonObject top(JsonCursor{&j, file.string(), ""},
                       {"name", "title", "paper", "section", "description", "claim", "preset", "detector", "params",
                        "sensor", "scenes", "seed", "runs", "repeat", "vsd", "columns", "arms", "ratios"});
  const ArmDefaults defaults = ParseHeader(top, x);
  ParseColumns(top, x);
  ParseArms(top, defaults, x);
  ParseRatios(top, x);
  return x;
}

ExperimentResult RunPaperExperiment(Experiment x, const ExperimentRunOptions& options) {
  if (options.runs > 0) x.runs = options.runs;
  if (options.scenes > 0) {
    for (ExperimentArm& a : x.arms) a.scenes = options.scenes;
  }
  ExperimentResult res;
  res.dir = options.out;
  fs::create_directories(res.dir);
  res.db = options.db.empty() ? res.dir / "experiments.sqlite" : options.db;
  const ModelLibrary library = ModelLibrary::Default();
  const double t_start = NowMs();
  long total = 0;
  for (const ExperimentArm& a : x.arms) total += static_cast<long>(a.scenes) * x.runs;
  Progress bar("experiment " + x.name, total);
  RunContext c(x, options, res.db, library, bar);
  std::map<std::string, std::vector<json>> scores_of;  // arm id -> per-run SCORES.json
  for (int k = 0; k < x.runs; ++k) {
    for (const ExperimentArm& a : x.arms) scores_of[a.id].push_back(RunArm(c, a, k));
  }
  bar.Done();

  json arms_out = json::array();
  res.summary = json::object();
  for (const ExperimentArm& a : x.arms) {
    arms_out.push_back(PoolArm(x, a, scores_of[a.id]));
    res.summary[a.id] = arms_out.back()["stats"];
  }
  json cols = json::array();
  for (const ExperimentColumn& col : x.columns) {
    cols.push_back({{"key", col.key}, {"label", col.label}, {"format", col.format}});
  }
  res.wall_s = (NowMs() - t_start) / 1000;
  res.runs_wall_s = c.runs_wall_s;
  res.experiment = {{"name", x.name},         {"title", x.title},
                    {"paper", x.paper},       {"section", x.section},
                    {"description", x.description}, {"claim", x.claim},
                    {"file", x.file.string()}, {"detector", x.detector},
                    {"seed", x.seed},         {"runs", x.runs},
                    {"repeat", x.repeat},     {"columns", cols},
                    {"arms", arms_out},       {"ratios", RatiosJson(x, res.summary)},
                    {"warnings", c.warnings}, {"wall_s", res.wall_s},
                    {"runs_wall_s", res.runs_wall_s}};
  WriteJsonAtomic(res.dir / "experiment.json", res.experiment);
  if (options.report) res.report_html = WriteExperimentReport(res.dir);
  return res;
}

}  // namespace testbed
