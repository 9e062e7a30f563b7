// testbed optimize init|enqueue|work|status|requeue: parameter optimisation of a detector on one
// fixed validation set, the experiment runner of paper 003 (sections 3.4.3-3.4.4) over
// the experiment database (eval/experiment_db.h; tools/optimizer.h for the pieces).
//
//   testbed optimize init --study S --preset P --detector D --scenes N --seed K [--sensor X]
//                         [--score success_rate] [--minimize] --dir DIR [--db F]
//       makes the study and generates its validation set once (DIR/validation/dataset, by
//       the closed loop with the `null` detector); writes DIR/study.json (the study's name
//       and database, read by `testbed report DIR`). Rerunning it with the same spec keeps
//       the validation set.
//   testbed optimize enqueue --study S [--params FILE_OR_JSON]... [--grid KEY=a:b:step|v1,v2]...
//       every --params base (default {}) with the cartesian grid laid over it; each set
//       canonicalised (defaults filled in when it validates) and queued once per study.
//   testbed optimize work --study S [--max N] [--search] [--top K] [--idle-exit | --poll-s S]
//       the worker: claims the next queued set (atomically: several workers on one
//       database never run a set twice), runs the cheap validity tests (parameters parse,
//       the detector can be constructed; a failing set is marked invalid with the reason
//       and skipped), evaluates a valid one on the study's validation set (closed loop
//       with reuse_dataset; run folder DIR/runs/set_NNNNNN, run kind "optimize"), records
//       the run linked to the set with its objective, and marks it done. With --search an
//       empty queue is refilled with the neighbours of the K best done sets (one parameter
//       changed at a time, tools/optimizer.h; a set whose neighbours are all in the study
//       is passed over for the next best); it stops after --max experiments, or when
//       nothing new is left (--poll-s: waits for new sets instead).
//   testbed optimize status --study S [--json]
//       the sets best first: id, status, objective, parameters that differ from the
//       detector's defaults, run id; invalid ones with their reason.
//   testbed optimize requeue --study S
//       sets left running by a killed worker back to queued (no worker may be running).
// The database is --db, else env TESTBED_DB, else ./experiments.sqlite.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <thread>

#include "detectors/detector.h"
#include "eval/experiment_db.h"
#include "models/model_library.h"
#include "scenes/generators.h"
#include "sim/sensor.h"
#include "tools/cli_common.h"
#include "tools/closed_loop.h"
#include "tools/commands.h"
#include "tools/optimizer.h"
#include "tools/progress.h"
#include "tools/timing.h"

namespace testbed {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path DbPath(const std::string& db) {
  fs::path p = db.empty() ? DefaultExperimentDbPath() : fs::path(db);
  return fs::absolute(p).lexically_normal();
}

ExperimentDb OpenDb(const std::string& db, bool create) {
  ExperimentDbOptions o;
  o.create = create;
  return ExperimentDb::Open(DbPath(db), o);
}

fs::path AbsDir(const fs::path& p) {
  fs::path a = fs::absolute(p).lexically_normal();
  if (!a.has_filename()) a = a.parent_path();
  return a;
}

// A preset / sensor given as a file is stored by its absolute path, so workers started
// elsewhere find it; a name stays a name.
std::string StoredName(const std::string& arg) {
  if (!arg.empty() && fs::is_regular_file(arg)) return fs::absolute(arg).lexically_normal().string();
  return arg;
}

// A flattened score key ("success_rate", "detector_stats.recognition.mean_refine_inliers").
std::optional<double> ScoreOf(const json& scores, const std::string& key) {
  if (auto it = scores.find(key); it != scores.end()) {
    if (it->is_number()) return it->get<double>();
    if (it->is_boolean()) return it->get<bool>() ? 1.0 : 0.0;
    return std::nullopt;
  }
  const json* j = &scores;
  std::stringstream ss(key);
  std::string part;
  while (std::getline(ss, part, '.')) {
    if (!j->is_object() || !j->contains(part)) return std::nullopt;
    j = &(*j)[part];
  }
  if (j->is_number()) return j->get<double>();
  return std::nullopt;
}

std::string Fmt4(std::optional<double> v) {
  if (!v) return "-";
  char b[32];
  std::snprintf(b, sizeof(b), "%.4f", *v);
  return b;
}

std::string SetName(std::int64_t id) {
  char b[32];
  std::snprintf(b, sizeof(b), "set_%06lld", static_cast<long long>(id));
  return b;
}

json DiffOf(const ParamSet& p) {
  json defaults = json::object();
  try {
    defaults = DefaultParamsJson(FindDetector(p.detector));
  } catch (const std::exception&) {
  }
  try {
    return ParamsDiff(json::parse(p.params_json), defaults);
  } catch (const json::exception&) {
    return p.params_json;
  }
}

std::string ValidationText(const Study& st) {
  std::string s = "preset " + st.preset + ", " + std::to_string(st.scenes) + " scenes, seed " +
                  std::to_string(st.seed);
  if (!st.sensor.empty()) s += ", sensor " + st.sensor;
  return s;
}

json StudyJson(const Study& st, const fs::path& db) {
  json defaults = json::object();
  try {
    defaults = DefaultParamsJson(FindDetector(st.detector));
  } catch (const std::exception&) {
  }
  return json{{"kind", "optimize_study"},
              {"study", st.name},
              {"db", db.string()},
              {"detector", st.detector},
              {"validation", json::parse(st.ValidationJson())},
              {"objective", st.objective},
              {"goal", st.minimize ? "min" : "max"},
              {"dataset", st.dataset_dir},
              {"dir", st.dir},
              {"detector_defaults", defaults},
              {"created_utc", st.created_utc}};
}

// ------------------------------------------------------------------------ init

struct InitArgs {
  std::string study, preset, detector, sensor, score = "success_rate", dir, db;
  int scenes = 0, threads = 0;
  std::uint64_t seed = 0;
  bool minimize = false;
};

int Init(const InitArgs& a) {
  const DetectorInfo& info = FindDetector(a.detector);
  CheckObjectiveName(a.score);
  const ScenePreset preset = FindPreset(a.preset);
  std::optional<SensorPreset> sensor;
  if (!a.sensor.empty()) {
    try {
      sensor = LoadSensorPreset(a.sensor);
    } catch (const std::runtime_error& e) {
      throw std::invalid_argument(std::string("--sensor: ") + e.what());
    }
  }
  const fs::path dir = AbsDir(a.dir);
  const fs::path db_path = DbPath(a.db);
  ExperimentDb db = OpenDb(a.db, true);

  Study st;
  st.name = a.study;
  st.detector = info.name;
  st.preset = StoredName(a.preset);
  st.scenes = a.scenes;
  st.seed = static_cast<std::int64_t>(a.seed);
  st.sensor = StoredName(a.sensor);
  st.objective = a.score;
  st.minimize = a.minimize || ScoreIsLowerBetter(a.score);
  st.dir = dir.string();
  st.dataset_dir = (dir / "validation" / "dataset").string();

  const std::optional<Study> existing = db.FindStudy(st.name);
  if (existing && existing->dir != st.dir) {
    throw std::invalid_argument("--study " + st.name + ": exists in " + db_path.string() + " with folder " +
                                existing->dir + " (not --dir " + st.dir + ")");
  }
  if (existing) db.CreateStudy(st);  // throws naming what differs
  const bool have_dataset = fs::is_directory(fs::path(st.dataset_dir) / "test") &&
                            fs::exists(fs::path(st.dataset_dir) / "camera.json");
  int images = 0;
  double wall = 0;
  if (existing && have_dataset) {
    st = *existing;
    std::printf("study %s exists (same spec): validation set %s kept\n", st.name.c_str(), st.dataset_dir.c_str());
  } else {
    if (info.kind == DetectorInfo::Kind::kReference) {
      std::fprintf(stderr, "note: detector '%s' is a %s: it is handed the ground truth\n", info.name.c_str(),
                   kReferenceNote);
    }
    const fs::path vdir = dir / "validation";
    if (fs::exists(vdir)) fs::remove_all(vdir);  // an interrupted init: generate again
    ClosedLoopOptions loop;
    loop.preset = preset;
    loop.detector = "null";
    loop.scenes = a.scenes;
    loop.seed = a.seed;
    loop.threads = a.threads;
    loop.compute_vsd = false;
    loop.sensor = sensor;
    loop.kind = "optimize";
    loop.bench_extra = {{"optimize", {{"study", st.name}, {"role", "validation set"}}}};
    Progress bar("validation set", a.scenes);
    loop.progress = &bar;
    const ClosedLoopResult r = RunClosedLoop(loop, vdir);
    bar.Done();
    images = r.measures.images;
    wall = r.wall_s;
    st = db.CreateStudy(st);
  }
  WriteJsonAtomic(dir / "study.json", StudyJson(st, db_path));
  std::printf("study %s: detector %s, validation set %s -> %s%s; objective %s (%s); database %s\n",
              st.name.c_str(), st.detector.c_str(), ValidationText(st).c_str(), st.dataset_dir.c_str(),
              images > 0 ? (" (" + std::to_string(images) + " images, " + Fmt4(wall) + " s)").c_str() : "",
              st.objective.c_str(), st.minimize ? "lower is better" : "higher is better", db_path.c_str());
  std::cout << json{{"study", st.name}, {"dir", st.dir}, {"dataset", st.dataset_dir}, {"db", db_path.string()},
                    {"study_json", (dir / "study.json").string()}}
                   .dump()
            << "\n";
  return 0;
}

// ------------------------------------------------------------------------ enqueue

int Enqueue(const std::string& study_name, const std::string& db_arg, const std::vector<std::string>& params_args,
            const std::vector<std::string>& grid_args) {
  ExperimentDb db = OpenDb(db_arg, false);
  const Study st = db.GetStudy(study_name);
  const DetectorInfo& info = FindDetector(st.detector);
  std::vector<json> bases;
  for (const std::string& arg : params_args) {
    const std::string text = ReadParamsArg(arg);
    json j;
    try {
      j = json::parse(text);
    } catch (const json::exception& e) {
      throw std::invalid_argument("--params " + arg + ": not valid JSON: " + e.what());
    }
    if (!j.is_object()) throw std::invalid_argument("--params " + arg + ": expected a JSON object of parameters");
    bases.push_back(j);
  }
  if (bases.empty()) bases.push_back(json::object());
  std::vector<ParamGridAxis> axes;
  for (const std::string& g : grid_args) {
    axes.push_back(ParseParamGridAxis(g, info));
    for (std::size_t k = 0; k + 1 < axes.size(); ++k) {
      if (axes[k].key == axes.back().key) throw std::invalid_argument("--grid " + g + ": key given twice");
    }
  }
  const std::vector<json> sets = ExpandParamGrid(bases, axes);
  int added = 0, existing = 0, invalid = 0;
  json ids = json::array();
  for (std::size_t i = 0; i < sets.size(); ++i) {
    std::string why;
    const std::string canonical =
        CanonicalQueuedParams(st.detector, sets[i].dump(), &why, "parameter set " + std::to_string(i + 1));
    bool inserted = false;
    const std::int64_t id = db.Enqueue(st.detector, canonical, st.name, &inserted);
    ids.push_back(id);
    const ParamSet p = db.GetParamSet(id);
    if (inserted) {
      ++added;
      invalid += !why.empty();
      std::printf("queued set %lld: %s%s\n", static_cast<long long>(id), DiffOf(p).dump().c_str(),
                  why.empty() ? "" : ("  (will be marked invalid: " + why + ")").c_str());
    } else {
      ++existing;
      std::printf("set %lld already in study %s (%s): %s\n", static_cast<long long>(id), st.name.c_str(),
                  ParamStatusName(p.status), DiffOf(p).dump().c_str());
    }
  }
  std::printf("study %s: %zu sets given, %d queued, %d already in the study%s\n", st.name.c_str(), sets.size(),
              added, existing,
              invalid ? (", " + std::to_string(invalid) + " of the new ones fail validation").c_str() : "");
  std::cout << json{{"study", st.name}, {"given", sets.size()}, {"queued", added}, {"existing", existing},
                    {"ids", ids}}
                   .dump()
            << "\n";
  return 0;
}

// ------------------------------------------------------------------------ work

struct WorkArgs {
  std::string study, db;
  int max = 0, top = 3, threads = 0;
  bool search = false, idle_exit = false, vsd = false;
  double poll_s = 0;
  std::vector<std::string> search_keys, freeze, candidates;
};

// Queues the new neighbours of the `top` best done sets that still have new ones: down
// the ranking, a set whose neighbours are all in the study already is passed over (so a
// plateau of equal objectives does not end the search while a set on it has unexplored
// neighbours). Returns how many were queued; 0 when every done set's neighbourhood is
// explored.
int QueueNeighbours(ExperimentDb& db, const Study& st, const DetectorInfo& info, int top,
                    const NeighbourOptions& nopt, std::vector<std::int64_t>* from) {
  int added = 0;
  int used = 0;
  for (const ParamSet& p : db.RankedParamSets(st.name)) {
    if (used >= top) break;
    if (p.status != ParamStatus::kDone || !p.objective) break;  // ranked: the rest are worse
    json params;
    try {
      params = json::parse(p.params_json);
    } catch (const json::exception&) {
      continue;
    }
    int from_this = 0;
    for (const json& n : Neighbours(params, info, nopt)) {
      const std::string canonical = CanonicalQueuedParams(st.detector, n.dump());
      bool inserted = false;
      db.Enqueue(st.detector, canonical, st.name, &inserted);
      from_this += inserted;
    }
    if (from_this > 0) {
      ++used;
      added += from_this;
      from->push_back(p.id);
    }
  }
  return added;
}

int Work(const WorkArgs& a) {
  ExperimentDb db = OpenDb(a.db, false);
  const Study st = db.GetStudy(a.study);
  const DetectorInfo& info = FindDetector(st.detector);
  if (!fs::is_directory(st.dataset_dir)) {
    throw std::invalid_argument("study " + st.name + ": validation dataset " + st.dataset_dir +
                                ": missing (rerun testbed optimize init with the same flags)");
  }
  NeighbourOptions nopt;
  for (const std::string& k : a.search_keys) nopt.only.insert(k);
  for (const std::string& k : a.freeze) nopt.frozen.insert(k);
  for (const std::string& c : a.candidates) ParseCandidates(c, &nopt.candidates);
  for (const auto& keys : {nopt.only, nopt.frozen}) {
    for (const std::string& k : keys) {
      if (std::none_of(info.params.begin(), info.params.end(), [&](const ParamSpec& s) { return s.key == k; })) {
        throw std::invalid_argument("--search-keys / --freeze " + k + ": not a parameter of detector " + info.name);
      }
    }
  }
  const ScenePreset preset = FindPreset(st.preset);
  if (info.kind == DetectorInfo::Kind::kReference) {
    std::fprintf(stderr, "note: detector '%s' is a %s: it is handed the ground truth\n", info.name.c_str(),
                 kReferenceNote);
  }
  const ModelLibrary library = ModelLibrary::Default();
  const fs::path runs_dir = fs::path(st.dir) / "runs";
  const bool vsd = a.vsd || st.objective == "bop19_average_recall" || st.objective == "bop19_average_recall_vsd";

  int ran = 0, invalid = 0, searches = 0;
  json ran_ids = json::array(), invalid_ids = json::array();
  // One bar over the scenes of the sets this worker expects to take (--max, else the
  // queue as it is); a new one when the queue grew (search) past it.
  std::unique_ptr<Progress> bar;
  long bar_total = 0, bar_done = 0;
  auto claim_bar = [&]() -> Progress* {
    if (bar && bar_done < bar_total) return bar.get();
    if (bar) bar->Done();
    ParamSetFilter q;
    q.study = st.name;
    q.status = ParamStatus::kQueued;
    const long sets = a.max > 0 ? a.max - ran : 1 + static_cast<long>(db.ListParamSets(q).size());
    bar_total = std::max(1L, sets) * st.scenes;
    bar_done = 0;
    bar = std::make_unique<Progress>("optimize " + st.name, bar_total);
    return bar.get();
  };
  auto tick_rest = [&](Progress* b, long ticked) {
    if (ticked < st.scenes) b->Tick(st.scenes - ticked);
    bar_done += st.scenes;
  };
  const double t0 = NowMs();
  while (a.max == 0 || ran < a.max) {
    std::optional<ParamSet> p = db.ClaimNext(st.detector, st.name);
    if (!p) {
      if (a.search) {
        std::vector<std::int64_t> from;
        const int added = QueueNeighbours(db, st, info, a.top, nopt, &from);
        if (added > 0) {
          ++searches;
          std::string f;
          for (std::int64_t id : from) f += (f.empty() ? "" : ", ") + std::to_string(id);
          std::printf("search: queued %d neighbours of set%s %s (the best with unexplored neighbours)\n", added,
                      from.size() > 1 ? "s" : "", f.c_str());
          std::fflush(stdout);
          continue;
        }
      }
      if (a.poll_s > 0) {
        std::this_thread::sleep_for(std::chrono::duration<double>(a.poll_s));
        continue;
      }
      break;
    }
    Progress* set_bar = claim_bar();
    // The cheap tests first: a failing set is marked and skipped.
    const std::string problem = ValidityProblem(st.detector, p->params_json);
    if (!problem.empty()) {
      tick_rest(set_bar, 0);
      db.MarkInvalid(p->id, problem);
      ++invalid;
      invalid_ids.push_back(p->id);
      std::printf("set %lld: invalid: %s\n", static_cast<long long>(p->id), problem.c_str());
      std::fflush(stdout);
      continue;
    }
    const fs::path run_dir = runs_dir / SetName(p->id);
    if (fs::exists(run_dir)) fs::remove_all(run_dir);  // an attempt that did not finish
    ClosedLoopOptions loop;
    loop.preset = preset;
    loop.detector = st.detector;
    loop.params_text = p->params_json;
    loop.scenes = st.scenes;
    loop.seed = static_cast<std::uint64_t>(st.seed);
    loop.threads = a.threads;
    loop.compute_vsd = vsd;
    loop.kind = "optimize";
    loop.bench_extra = {{"optimize", {{"study", st.name}, {"param_set", p->id}, {"objective", st.objective}}}};
    loop.library = &library;
    loop.reuse_dataset = st.dataset_dir;
    loop.progress = set_bar;
    ClosedLoopResult r;
    try {
      r = RunClosedLoop(loop, run_dir);
      bar_done += st.scenes;
    } catch (const std::exception& e) {
      tick_rest(set_bar, st.scenes);  // how far it got is unknown: the bar goes on
      std::string m = e.what();
      for (char& c : m) {
        if (c == '\n') c = ' ';
      }
      db.MarkInvalid(p->id, "run failed: " + m);
      ++invalid;
      invalid_ids.push_back(p->id);
      std::printf("set %lld: run failed, marked invalid: %s\n", static_cast<long long>(p->id), m.c_str());
      std::fflush(stdout);
      continue;
    }
    const std::optional<double> objective = ScoreOf(r.scores, st.objective);
    RunRecord rec;
    rec.kind = RunKind::kOptimize;
    rec.preset = r.bench.value("preset", preset.name);
    rec.detector = st.detector;
    rec.seed = st.seed;
    rec.scenes = st.scenes;
    rec.images = r.measures.images;
    rec.params_json = r.bench.at("params").dump();
    rec.params_id = p->id;
    rec.run_dir = run_dir.string();
    rec.note = "study " + st.name + ", set " + std::to_string(p->id) + (r.reference ? std::string(" (reference)") : "");
    rec.scores_json = r.scores.dump();
    rec.bench_json = r.bench.dump();
    rec.images_results = r.image_results;
    const std::int64_t run_id = db.AddRun(rec);
    db.MarkDone(p->id, run_id, objective);
    ++ran;
    ran_ids.push_back(p->id);
    std::printf("set %lld: %s %s (run %lld, %.2f s) %s%s\n", static_cast<long long>(p->id), st.objective.c_str(),
                Fmt4(objective).c_str(), static_cast<long long>(run_id), r.wall_s, DiffOf(*p).dump().c_str(),
                objective ? "" : "  (the objective is absent from SCORES.json: it does not apply)");
    std::fflush(stdout);
  }
  if (bar) bar->Done();
  const double wall = (NowMs() - t0) / 1000;
  const std::optional<ParamSet> best = db.BestParamSet(st.name);
  if (best) {
    std::printf("best: set %lld %s %s %s (run %s); this worker: %d run, %d invalid, %.1f s\n",
                static_cast<long long>(best->id), st.objective.c_str(), Fmt4(best->objective).c_str(),
                DiffOf(*best).dump().c_str(), best->run_id ? std::to_string(*best->run_id).c_str() : "-", ran,
                invalid, wall);
  } else {
    std::printf("best: none yet (no set of study %s is done); this worker: %d run, %d invalid, %.1f s\n",
                st.name.c_str(), ran, invalid, wall);
  }
  json j = {{"study", st.name}, {"ran", ran_ids}, {"invalid", invalid_ids}, {"searches", searches}, {"wall_s", wall}};
  if (best) {
    j["best"] = {{"id", best->id}, {"objective", *best->objective}, {"params", json::parse(best->params_json)},
                 {"params_diff", DiffOf(*best)}, {"run_id", best->run_id ? json(*best->run_id) : json()}};
  }
  std::cout << j.dump() << "\n";
  return 0;
}

// ------------------------------------------------------------------------ status

int Status(const std::string& study_name, const std::string& db_arg, bool as_json) {
  ExperimentDb db = OpenDb(db_arg, false);
  const Study st = db.GetStudy(study_name);
  const std::vector<ParamSet> ranked = db.RankedParamSets(st.name);
  std::map<std::string, int> counts;
  for (const ParamSet& p : ranked) ++counts[ParamStatusName(p.status)];
  if (as_json) {
    json j = {{"study", st.name},
              {"detector", st.detector},
              {"validation", json::parse(st.ValidationJson())},
              {"objective", st.objective},
              {"goal", st.minimize ? "min" : "max"},
              {"dataset", st.dataset_dir},
              {"dir", st.dir},
              {"counts", counts},
              {"sets", ParamSetsJson(ranked)}};
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::printf("study %s: detector %s; validation set %s (%s); objective %s (%s)\n", st.name.c_str(),
              st.detector.c_str(), ValidationText(st).c_str(), st.dataset_dir.c_str(), st.objective.c_str(),
              st.minimize ? "lower is better" : "higher is better");
  std::printf("sets: %d done, %d running, %d queued, %d invalid\n", counts["done"], counts["running"],
              counts["queued"], counts["invalid"]);
  if (ranked.empty()) {
    std::printf("no parameter sets yet (testbed optimize enqueue --study %s ...)\n", st.name.c_str());
    return 0;
  }
  PrintParamSetTable(ranked, st.objective, false, std::cout);
  if (const std::optional<ParamSet> best = db.BestParamSet(st.name)) {
    std::printf("best: set %lld %s %s %s\n", static_cast<long long>(best->id), st.objective.c_str(),
                Fmt4(best->objective).c_str(), DiffOf(*best).dump().c_str());
  }
  return 0;
}

// Sets left running by a worker that was killed go back to the queue.
int Requeue(const std::string& study_name, const std::string& db_arg) {
  ExperimentDb db = OpenDb(db_arg, false);
  const Study st = db.GetStudy(study_name);
  ParamSetFilter f;
  f.study = st.name;
  f.status = ParamStatus::kRunning;
  json ids = json::array();
  for (const ParamSet& p : db.ListParamSets(f)) {
    db.Requeue(p.id);
    ids.push_back(p.id);
  }
  std::printf("study %s: %zu running set(s) queued again\n", st.name.c_str(), ids.size());
  std::cout << json{{"study", st.name}, {"requeued", ids}}.dump() << "\n";
  return 0;
}

}  // namespace

int RunOptimize(int argc, char** argv) {
  CLI::App app{"Parameter optimisation of a detector on one fixed validation set (paper 003's experiment "
               "runner): init makes a study and generates its validation set once, enqueue queues parameter "
               "sets (bases x grid), work evaluates queued sets (several workers may share the database; "
               "--search explores the neighbours of the best sets), status lists the sets best first. "
               "`testbed report DIR` draws the study (objective per experiment, histogram, best sets). "
               "The database is --db, else env TESTBED_DB, else ./experiments.sqlite.",
               "testbed optimize"};
  app.require_subcommand(1);
  std::string db;

  InitArgs ia;
  CLI::App* init = app.add_subcommand("init", "make a study and generate its validation set once into DIR");
  init->add_option("--study", ia.study, "study name (letters, digits, _ - .)")->required();
  init->add_option("--preset", ia.preset, "scene preset of the validation set (name or JSON file)")->required();
  init->add_option("--detector", ia.detector, "detector whose parameters are optimised")->required();
  init->add_option("--scenes", ia.scenes, "scenes of the validation set")->required()->check(CLI::Range(1, 1000000));
  init->add_option("--seed", ia.seed, "seed of the validation set (scene i uses SceneSeed(seed, i))")->required();
  init->add_option("--sensor", ia.sensor, "sensor model for every camera (name or file; default: each camera's own)");
  init->add_option("--score", ia.score, "objective: a score key of SCORES.json (flattened keys allowed)")
      ->capture_default_str();
  init->add_flag("--minimize", ia.minimize, "lower objective is better (automatic for fppi and times)");
  init->add_option("--dir", ia.dir, "study folder: validation/dataset, runs/, study.json")->required();
  init->add_option("--db", db, "experiment database file (created if missing)");
  AddThreadsFlag(*init, ia.threads);

  std::string study;
  std::vector<std::string> params_args, grid_args;
  CLI::App* enqueue = app.add_subcommand("enqueue", "queue parameter sets: every --params base x the --grid");
  enqueue->add_option("--study", study, "study name")->required();
  enqueue->add_option("--params", params_args, "base set: JSON object text or a file (repeatable; default {})");
  enqueue->add_option("--grid", grid_args, "KEY=a:b:step or KEY=v1,v2,... (repeatable: a cartesian grid)");
  enqueue->add_option("--db", db, "experiment database file");

  WorkArgs wa;
  CLI::App* work = app.add_subcommand("work", "evaluate queued sets of a study (the worker loop)");
  work->add_option("--study", wa.study, "study name")->required();
  work->add_option("--max", wa.max, "stop after N experiments run by this worker (0: no limit)")
      ->check(CLI::Range(0, 100000000));
  work->add_flag("--search", wa.search, "when the queue is empty, queue the neighbours of the --top best sets");
  work->add_option("--top", wa.top, "number of best sets whose neighbours --search queues")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  work->add_option("--search-keys", wa.search_keys, "only these parameters are changed by --search (repeatable)");
  work->add_option("--freeze", wa.freeze, "parameters --search never changes (repeatable; seeds and cache always)");
  work->add_option("--candidates", wa.candidates, "KEY=v1,v2,...: values --search tries for a string parameter");
  CLI::Option* idle = work->add_flag("--idle-exit", wa.idle_exit, "exit when nothing is queued (the default)");
  work->add_option("--poll-s", wa.poll_s, "when idle, poll the database every S seconds instead of exiting")
      ->check(CLI::Range(0.01, 86400.0))
      ->excludes(idle);
  work->add_flag("--vsd", wa.vsd, "compute VSD even when the objective does not need it");
  work->add_option("--db", db, "experiment database file");
  AddThreadsFlag(*work, wa.threads);

  bool as_json = false;
  CLI::App* status = app.add_subcommand("status", "the sets of a study, best first");
  status->add_option("--study", study, "study name")->required();
  status->add_option("--db", db, "experiment database file");
  status->add_flag("--json", as_json, "print JSON instead of a table");

  CLI::App* requeue = app.add_subcommand(
      "requeue", "put a study's running sets back in the queue (after a worker was killed; run it only "
                 "while no worker of the study is running)");
  requeue->add_option("--study", study, "study name")->required();
  requeue->add_option("--db", db, "experiment database file");

  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;
  if (requeue->parsed()) return Requeue(study, db);
  if (init->parsed()) {
    ia.db = db;
    return Init(ia);
  }
  if (enqueue->parsed()) return Enqueue(study, db, params_args, grid_args);
  if (work->parsed()) {
    wa.db = db;
    return Work(wa);
  }
  if (status->parsed()) return Status(study, db, as_json);
  return 1;
}

}  // namespace testbed
