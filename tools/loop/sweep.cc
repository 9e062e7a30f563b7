// A sweep over a grid of knobs (see sweep.h), as passes: base -> grid and point documents
// -> folder identity -> points (closed loop, row, database) -> table and breaking points.
#include "tools/loop/sweep.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>

#include "eval/experiment_db.h"
#include "eval/report.h"
#include "models/model_library.h"
#include "sim/sensor.h"
#include "tools/loop/closed_loop.h"
#include "tools/loop/detect_common.h"
#include "tools/loop/files.h"
#include "tools/loop/run_identity.h"
#include "tools/loop/timing.h"
#include "tools/progress.h"

namespace testbed {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

bool StartsWith(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }

std::string PointName(int index) {
  char b[32];
  std::snprintf(b, sizeof(b), "%04d", index);
  return b;
}

// DIR with a trailing slash dropped, absolute.
fs::path AbsoluteDir(const fs::path& dir) {
  fs::path d = fs::absolute(dir).lexically_normal();
  if (!d.has_filename()) d = d.parent_path();
  return d;
}

// The best set of a `testbed optimize` study as the base parameters (--params-from-study).
void TakeStudyParams(const SweepOptions& o, SweepBase& base) {
  const std::string& name = o.params_from_study;
  if (!o.params_file.empty()) throw std::invalid_argument("--params-from-study: give it or --params, not both");
  std::vector<fs::path> candidates;
  if (!o.db.empty()) {
    candidates.push_back(o.db);
  } else {
    if (!o.out.empty()) candidates.push_back(AbsoluteDir(o.out).parent_path() / "experiments.sqlite");
    candidates.push_back(DefaultExperimentDbPath());
  }
  std::optional<Study> study;
  fs::path study_db;
  for (const fs::path& c : candidates) {
    if (!IsExperimentDbUrl(c.string()) && !fs::is_regular_file(c)) continue;
    ExperimentDbOptions dbo;
    dbo.create = false;
    if ((study = ExperimentDb::Open(c, dbo).FindStudy(name))) {
      study_db = c;
      break;
    }
  }
  if (!study) {
    std::string where;
    for (const fs::path& c : candidates) where += (where.empty() ? "" : ", ") + c.string();
    throw std::invalid_argument("--params-from-study " + name + ": no such study in " + where + " (pass --db)");
  }
  if (study->detector != o.detector) {
    throw std::invalid_argument("--params-from-study " + name + ": the study is of detector '" + study->detector +
                                "', not --detector " + o.detector);
  }
  ExperimentDbOptions dbo;
  dbo.create = false;
  const std::optional<ParamSet> best = ExperimentDb::Open(study_db, dbo).BestParamSet(name);
  if (!best) {
    throw std::invalid_argument("--params-from-study " + name + ": no set of the study is done yet (" +
                                study_db.string() + ")");
  }
  base.params_text = best->params_json;
  base.params_origin = {{"study", name}, {"db", study_db.string()}, {"param_set", best->id},
                        {"objective", study->objective}, {"value", *best->objective}};
  std::fprintf(stderr, "base parameters: study %s, best set %lld (%s %.4f): %s\n", name.c_str(),
               static_cast<long long>(best->id), study->objective.c_str(), *best->objective,
               best->params_json.c_str());
}

// The sensor document of a single-sensor run (--sensor, else the preset camera's).
void LoadSensorDocument(const SweepOptions& o, SweepBase& base) {
  base.docs.sensor_name = o.sensor.empty() ? base.preset.camera.sensor : o.sensor;
  SensorPreset sp;
  try {
    sp = LoadSensorPreset(base.docs.sensor_name);
  } catch (const std::runtime_error& e) {
    throw std::invalid_argument(std::string(o.sensor.empty() ? "preset camera sensor: " : "--sensor: ") + e.what());
  }
  base.docs.sensor = sp.source.empty() ? json{{"name", sp.name}, {"type", "ideal"}}
                                       : ParseSweepJson(ReadTextFile(sp.source), sp.source);
}

struct PointSetup {
  GridPoint point;
  std::string label;  // "KEY=V, KEY=V"
  ScenePreset preset;
  std::optional<SensorPreset> sensor;
  std::string sensor_json;  // when varied
  std::string params_text;
};

// Every point's documents, parsed by their own strict parsers.
std::vector<PointSetup> PointSetups(const SweepOptions& o, const SweepBase& base, const std::vector<SweepAxis>& axes) {
  bool sensor_varied = !o.sensor.empty();
  for (const SweepAxis& a : axes) sensor_varied |= StartsWith(a.key, "sensor.");
  std::vector<PointSetup> setups;
  for (const GridPoint& p : ExpandGrid(axes)) {
    PointSetup s;
    s.point = p;
    SweepDocuments d = base.docs;
    std::vector<std::string> parts;
    for (std::size_t k = 0; k < axes.size(); ++k) {
      ApplyKnob(axes[k].key, p.values[k], base.docs, d);
      parts.push_back(axes[k].key + "=" + KnobValueText(p.values[k]));
    }
    s.label = JoinList(parts);
    const std::string where = "grid point " + std::to_string(p.index) + " (" + s.label + ")";
    try {
      s.preset = ParsePreset(d.preset.dump(), base.docs.preset_source);
      if (sensor_varied) {
        s.sensor_json = d.sensor.dump();
        s.sensor = ParseSensorPreset(s.sensor_json, base.docs.sensor_name);
      }
      s.params_text = d.params.dump();
      ParseDetectorParams(o.detector, s.params_text);
    } catch (const std::exception& e) {
      throw std::invalid_argument(where + ": " + e.what());
    }
    setups.push_back(std::move(s));
  }
  return setups;
}

// The sweep's identity (sweep_config.json): a folder holds one sweep (points of another
// would not compare).
json CheckSweepFolder(const SweepOptions& o, const SweepBase& base, const std::vector<SweepAxis>& axes) {
  RequireEmptyOrMarkedFolder(o.out, "sweep_config.json");  // never into a user's folder
  json config = {{"preset", base.preset.name},
                 {"preset_json", base.docs.preset},
                 {"detector", o.detector},
                 {"params", base.docs.params},
                 {"sensor", base.rig ? json(nullptr) : json(base.docs.sensor_name)},
                 {"sensor_override", !o.sensor.empty()},
                 {"seed", o.seed},
                 {"scenes", o.scenes},
                 {"vsd", o.vsd},
                 {"axes", json::array()}};
  for (const SweepAxis& a : axes) config["axes"].push_back({{"key", a.key}, {"values", a.values}});
  const fs::path config_file = o.out / "sweep_config.json";
  if (fs::exists(config_file)) {
    const json old = ParseSweepJson(ReadTextFile(config_file), config_file.string());
    if (old != config) {
      throw std::invalid_argument(config_file.string() +
                                  ": this folder holds a different sweep (preset, detector, params, sensor, seed, "
                                  "scenes or --vary differ); use another --out");
    }
  } else {
    WriteJsonAtomic(config_file, config);
  }
  fs::create_directories(o.out / "points");
  return config;
}

// Milliseconds of this invocation: overhead = wall - (generate + train + detect + score).
struct SweepTiming {
  double work = 0;  // generating (incl. render, write, stats), training, detecting, scoring
  double gen = 0, detect = 0, score = 0, db = 0, rows = 0, call = 0, lib = 0, table = 0, report = 0;
  json Json(double wall_ms, std::size_t run, int kept) const {
    const double overhead = std::max(0.0, wall_ms - work);
    return json{{"points_run", run}, {"points_kept", kept}, {"wall", wall_ms / 1000},
                {"generate_render_write_stats", gen / 1000}, {"train_detect", detect / 1000},
                {"score", score / 1000}, {"overhead", overhead / 1000},
                {"overhead_fraction", wall_ms > 0 ? overhead / wall_ms : 0},
                {"overhead_parts", {{"closed_loop_other", (call - (work - lib)) / 1000},
                                    {"point_rows_and_database", rows / 1000}, {"database", db / 1000},
                                    {"table", table / 1000}, {"report", report / 1000}}}};
  }
};

// Everything the points share.
struct PointContext {
  const SweepOptions& o;
  const std::vector<SweepAxis>& axes;
  fs::path dir_abs, db;
  const ModelLibrary& library;
  Progress& bar;
  std::unique_ptr<ExperimentDb> database;
  SweepTiming& timing;
};

// The point's row of point.json, from its closed-loop result.
json PointRow(const PointContext& c, const PointSetup& s, const fs::path& pdir, const json& knobs,
              const ClosedLoopResult& r) {
  json row = {{"point", s.point.index}, {"dir", "points/" + PointName(s.point.index)}, {"label", s.label},
              {"knobs", knobs}};
  const json measured = MeasuredStats(pdir / "dataset");
  row["measured"] = measured;
  json measured_knobs = json::object();
  for (const SweepAxis& a : c.axes) {
    const std::string stat = MeasuredStatOfKnob(a.key);
    if (!stat.empty() && measured.contains(stat)) measured_knobs[a.key] = {{"stat", stat}, {"value", measured[stat]}};
  }
  row["measured_knobs"] = measured_knobs;
  json scores = json::object();
  for (auto it = r.scores.begin(); it != r.scores.end(); ++it) {
    if (it.value().is_number()) scores[it.key()] = it.value();
  }
  row["scores"] = scores;
  BootstrapOptions bo;
  bo.resamples = c.o.bootstrap_resamples;
  bo.seed = c.o.seed ^ 0x5EEDB007ull;
  const Interval ci = BootstrapRatioCi(PerSceneRecall(r.scores), bo);
  row["ci"] = {{"recall", {{"lo", ci.lo}, {"hi", ci.hi}, {"scenes", ci.units}, {"confidence", bo.confidence},
                           {"resamples", bo.resamples}}}};
  row["time_s"] = r.bench.at("time_s");
  row["stopped_at_budget"] = r.bench.value("stopped_at_budget", false);
  return row;
}

// The point's run in the experiment database, from what the loop has in memory (RecordRun
// on the folder gives the same record, reading the dataset back).
std::int64_t RecordPoint(PointContext& c, const fs::path& pdir, const ClosedLoopResult& r) {
  if (!c.database) c.database = std::make_unique<ExperimentDb>(ExperimentDb::Open(c.db));
  RunRecord rec;
  rec.kind = RunKind::kSweep;
  rec.preset = r.bench.value("preset", "");
  rec.detector = c.o.detector;
  rec.seed = static_cast<std::int64_t>(c.o.seed);
  rec.scenes = c.o.scenes;
  rec.images = r.measures.images;
  rec.params_json = r.bench.at("params").dump();
  rec.run_dir = fs::absolute(pdir).lexically_normal().string();
  rec.note = r.bench.value("note", "");
  rec.scores_json = r.scores.dump();
  rec.bench_json = r.bench.dump();
  rec.images_results = r.image_results;
  return c.database->AddRun(rec);
}

// One grid point: its closed loop in DIR/points/PPPP, its row, its run; point.json last.
void RunPoint(PointContext& c, const PointSetup& s) {
  const fs::path pdir = c.o.out / "points" / PointName(s.point.index);
  if (fs::exists(pdir)) fs::remove_all(pdir);  // interrupted before: redo
  ClosedLoopOptions loop;
  loop.preset = s.preset;
  loop.detector = c.o.detector;
  loop.params_text = s.params_text;
  loop.scenes = c.o.scenes;
  loop.seed = c.o.seed;
  loop.threads = c.o.threads;
  loop.compute_vsd = c.o.vsd;
  loop.sensor = s.sensor;
  loop.kind = "sweep";
  json knobs = json::object();
  for (std::size_t k = 0; k < c.axes.size(); ++k) knobs[c.axes[k].key] = s.point.values[k];
  loop.bench_extra = {{"sweep", {{"point", s.point.index}, {"knobs", knobs}, {"label", s.label},
                                 {"sweep_dir", c.dir_abs.string()}}}};
  if (!s.sensor_json.empty()) loop.bench_extra["sweep"]["sensor_json"] = json::parse(s.sensor_json);
  loop.progress = &c.bar;
  loop.library = &c.library;
  const double t_call0 = NowMs();
  const ClosedLoopResult r = RunClosedLoop(loop, pdir);
  SweepTiming& t = c.timing;
  t.call += NowMs() - t_call0;
  const double t_rest0 = NowMs();
  t.work += r.t_setup + r.t_write_results + r.t_gen + r.t_render + r.t_write + r.t_stats + r.t_train + r.t_detect +
            r.t_score;
  t.gen += r.t_setup + r.t_write_results + r.t_gen + r.t_render + r.t_write + r.t_stats;
  t.detect += r.t_train + r.t_detect;
  t.score += r.t_score;
  json row = PointRow(c, s, pdir, knobs, r);
  const double t_db0 = NowMs();
  const std::int64_t run_id = RecordPoint(c, pdir, r);
  t.db += NowMs() - t_db0;
  row["run_id"] = run_id;
  WriteJsonAtomic(pdir / "point.json", row);  // last: the point is finished
  t.rows += NowMs() - t_rest0;
}

// Breaking points: one curve along the break axis per combination of the other axes.
json BreakingPoints(const json& points, const std::vector<SweepAxis>& axes, int break_index, const BreakRule& rule) {
  json breaks = json::array();
  std::map<std::vector<double>, std::vector<const json*>> curves;  // other axes' values -> rows
  for (const json& row : points) {
    std::vector<double> other;
    for (std::size_t k = 0; k < axes.size(); ++k) {
      if (static_cast<int>(k) != break_index) other.push_back(row["knobs"][axes[k].key].get<double>());
    }
    curves[other].push_back(&row);
  }
  for (const auto& [other, rows] : curves) {
    std::vector<double> x;
    std::vector<std::optional<double>> y;
    json at = json::object();
    std::size_t o = 0;
    for (std::size_t k = 0; k < axes.size(); ++k) {
      if (static_cast<int>(k) != break_index) at[axes[k].key] = other[o++];
    }
    for (const json* row : rows) {
      x.push_back((*row)["knobs"][axes[break_index].key].get<double>());
      const json& sc = (*row)["scores"];
      y.push_back(sc.contains(rule.score) ? std::optional<double>(sc[rule.score].get<double>()) : std::nullopt);
    }
    const BreakingPoint bp = FindBreakingPoint(x, y, rule);
    json b = {{"rule", rule.text}, {"axis", axes[break_index].key}, {"at", at}, {"found", bp.found},
              {"points", rows.size()}, {"curve_complete", rows.size() == axes[break_index].values.size()}};
    if (bp.found) {
      b["knob"] = bp.knob;
      b["first_broken_point"] = (*rows[bp.first_broken])["point"];
      b["at_first_point"] = bp.at_first_point;
      b["interpolated"] = bp.interpolated;
    }
    if (std::none_of(y.begin(), y.end(), [](const auto& v) { return v.has_value(); })) {
      b["note"] = "score " + rule.score + " is absent from every point's SCORES.json (it does not apply)";
    }
    breaks.push_back(b);
  }
  return breaks;
}

// DIR/sweep.json minus its timing: the finished points on disk (all shards).
json SweepTable(const SweepOptions& o, const SweepBase& base, const json& config, const std::vector<PointSetup>& setups,
                const std::vector<SweepAxis>& axes, int break_index, const BreakRule& rule) {
  json points = json::array();
  for (const PointSetup& s : setups) {
    const fs::path f = o.out / "points" / PointName(s.point.index) / "point.json";
    if (fs::exists(f)) points.push_back(ParseSweepJson(ReadTextFile(f), f.string()));
  }
  const bool reference = base.info->kind == DetectorInfo::Kind::kReference;
  json sweep = {{"kind", "sweep"},
                {"preset", base.preset.name},
                {"detector", o.detector},
                {"detector_description", base.info->description},
                {"reference", reference},
                {"params", base.docs.params},
                {"sensor", config["sensor"]},
                {"seed", o.seed},
                {"scenes", o.scenes},
                {"axes", config["axes"]},
                {"break", {{"rule", rule.text}, {"score", rule.score}, {"level", rule.level},
                           {"axis", axes[break_index].key},
                           {"semantics", "first grid point (in --vary order) whose score meets the rule; the knob "
                                         "value is interpolated linearly between it and the previous point, or "
                                         "is the first point's value when that one already breaks"}}},
                {"breaking_points", BreakingPoints(points, axes, break_index, rule)},
                {"points_total", setups.size()},
                {"points_done", points.size()},
                {"complete", points.size() == setups.size()},
                {"points", points}};
  if (reference) sweep["note"] = std::string("gt-perturbed: ") + kReferenceNote;
  if (!base.params_origin.is_null()) sweep["params_from_study"] = base.params_origin;
  return sweep;
}

}  // namespace

SweepBase LoadSweepBase(const SweepOptions& o) {
  SweepBase base;
  base.info = &FindDetector(o.detector);
  base.params_text = ReadParamsFile(o.params_file);
  if (!o.params_from_study.empty()) TakeStudyParams(o, base);
  ParseDetectorParams(o.detector, base.params_text);
  base.preset = FindPreset(o.preset);
  base.docs.preset_source = base.preset.source;
  base.docs.preset = ParseSweepJson(ReadTextFile(base.preset.source), base.preset.source);
  base.docs.params = ParseSweepJson(base.params_text.empty() ? "{}" : base.params_text,
                                    !o.params_from_study.empty() ? "--params-from-study " + o.params_from_study
                                                                 : (o.params_file.empty() ? "--params"
                                                                                          : o.params_file.string()));
  base.docs.specs = base.info->params;
  base.rig = !base.preset.camera.rig_sensors.empty();
  if (base.rig && !o.sensor.empty()) {
    throw std::invalid_argument("--sensor: preset " + base.preset.name +
                                " has a multi-sensor rig (camera.rig_sensors); each rig sensor names its own");
  }
  if (!base.rig) LoadSensorDocument(o, base);
  base.keys = ValidKeys(base.docs);
  return base;
}

SweepResult RunKnobSweep(const SweepOptions& o, const SweepBase& base) {
  const double t_start = NowMs();
  if (o.out.empty()) throw std::invalid_argument("--out is required (see --help)");
  if (o.vary.empty()) throw std::invalid_argument("--vary is required (see --help; --list-keys lists the keys)");
  const std::vector<SweepAxis> axes = ParseSweepAxes(
      o.vary, base.keys,
      "preset " + base.preset.name + (base.rig ? "" : ", sensor " + base.docs.sensor_name) + " and detector " +
          o.detector);
  SweepResult res;
  res.rule = ParseSweepBreakRule(o.break_rule);
  const int break_index = BreakAxisIndex(axes, o.break_axis);
  const Shard shard = ParseShard(o.shard);
  const std::vector<PointSetup> setups = PointSetups(o, base, axes);
  const json config = CheckSweepFolder(o, base, axes);
  res.dir = o.out;
  const fs::path dir_abs = AbsoluteDir(o.out);
  res.db = o.db.empty() ? dir_abs.parent_path() / "experiments.sqlite" : o.db;
  if (base.info->kind == DetectorInfo::Kind::kReference) {
    std::fprintf(stderr, "note: detector '%s' is a %s: it is handed the ground truth\n", o.detector.c_str(),
                 kReferenceNote);
  }

  std::vector<const PointSetup*> todo;
  for (const PointSetup& s : setups) {
    if (s.point.index % shard.count != shard.index) continue;
    if (fs::exists(o.out / "points" / PointName(s.point.index) / "point.json")) {
      ++res.points_kept;
      continue;
    }
    if (o.max_points > 0 && static_cast<int>(todo.size()) >= o.max_points) continue;
    todo.push_back(&s);
  }
  SweepTiming timing;
  const double t_lib0 = NowMs();
  const ModelLibrary library = ModelLibrary::Default();  // loading models: part of generating
  timing.lib = NowMs() - t_lib0;
  timing.gen += timing.lib;
  timing.work += timing.lib;
  Progress bar("sweep", static_cast<long>(todo.size()) * o.scenes);
  PointContext context{o, axes, dir_abs, res.db, library, bar, nullptr, timing};
  for (const PointSetup* s : todo) RunPoint(context, *s);
  bar.Done();

  const double t_table0 = NowMs();
  res.sweep = SweepTable(o, base, config, setups, axes, break_index, res.rule);
  timing.table = NowMs() - t_table0;
  res.sweep["timing"] = timing.Json(NowMs() - t_start, todo.size(), res.points_kept);
  WriteJsonAtomic(o.out / "sweep.json", res.sweep);
  if (o.report) {
    const double t0 = NowMs();
    res.report_html = WriteReport(o.out).index_html;
    timing.report = NowMs() - t0;
  }
  res.sweep["timing"] = timing.Json(NowMs() - t_start, todo.size(), res.points_kept);
  WriteJsonAtomic(o.out / "sweep.json", res.sweep);
  res.points_total = static_cast<int>(setups.size());
  res.points_run = static_cast<int>(todo.size());
  return res;
}

}  // namespace testbed
