// A parameter-optimisation study (see study.h).
#include "tools/loop/study.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>

#include "models/model_library.h"
#include "scenes/generators.h"
#include "sim/sensor.h"
#include "tools/loop/closed_loop.h"
#include "tools/loop/files.h"
#include "tools/loop/timing.h"
#include "tools/progress.h"
#include "eval/score_registry.h"

namespace testbed {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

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

std::string SetName(std::int64_t id) {
  char b[32];
  std::snprintf(b, sizeof(b), "set_%06lld", static_cast<long long>(id));
  return b;
}

void NoteReference(const DetectorInfo& info) {
  if (info.kind == DetectorInfo::Kind::kReference) {
    std::fprintf(stderr, "note: detector '%s' is a %s: it is handed the ground truth\n", info.name.c_str(),
                 kReferenceNote);
  }
}

// The validation set: the closed loop with the `null` detector into DIR/validation.
ClosedLoopResult GenerateValidationSet(const StudyInitOptions& a, const ScenePreset& preset,
                                       const std::optional<SensorPreset>& sensor, const Study& st,
                                       const fs::path& dir) {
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
  return r;
}

// The search options of a worker, every key checked against the detector's parameters.
NeighbourOptions WorkerNeighbourOptions(const StudyWorkerOptions& a, const DetectorInfo& info) {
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
  return nopt;
}

// One bar over the scenes of the sets this worker expects to take (max, else the queue as
// it is); a new one when the queue grew (search) past it.
class WorkerBar {
 public:
  WorkerBar(ExperimentDb& db, const Study& st, int max) : db_(db), st_(st), max_(max) {}
  Progress* Claim(int ran) {
    if (bar_ && done_ < total_) return bar_.get();
    if (bar_) bar_->Done();
    ParamSetFilter q;
    q.study = st_.name;
    q.status = ParamStatus::kQueued;
    const long sets = max_ > 0 ? max_ - ran : 1 + static_cast<long>(db_.ListParamSets(q).size());
    total_ = std::max(1L, sets) * st_.scenes;
    done_ = 0;
    bar_ = std::make_unique<Progress>("optimize " + st_.name, total_);
    return bar_.get();
  }
  // The set is over: the bar moves past its scenes (`ticked` of them were ticked already).
  void Finish(Progress* b, long ticked) {
    if (ticked < st_.scenes) b->Tick(st_.scenes - ticked);
    done_ += st_.scenes;
  }
  void Done() {
    if (bar_) bar_->Done();
  }

 private:
  ExperimentDb& db_;
  const Study& st_;
  int max_;
  std::unique_ptr<Progress> bar_;
  long total_ = 0, done_ = 0;
};

// What every set of a worker shares.
struct WorkerContext {
  const StudyWorkerOptions& a;
  ExperimentDb& db;
  const Study& st;
  const ScenePreset& preset;
  const ModelLibrary& library;
  bool vsd = false;
  StudyWorkerResult& res;
  const std::function<void(const Study&, const WorkerEvent&)>& on_event;
};

void Emit(const WorkerContext& c, const WorkerEvent& e) {
  if (c.on_event) c.on_event(c.st, e);
}

void MarkSetInvalid(WorkerContext& c, std::int64_t id, const std::string& reason, WorkerEvent::Kind kind) {
  c.db.MarkInvalid(id, kind == WorkerEvent::Kind::kRunFailed ? "run failed: " + reason : reason);
  ++c.res.invalid;
  c.res.invalid_ids.push_back(id);
  WorkerEvent e;
  e.kind = kind;
  e.set_id = id;
  e.reason = reason;
  Emit(c, e);
}

// The set's run recorded, linked to the set with its objective; the set marked done.
void RecordSet(WorkerContext& c, const ParamSet& p, const fs::path& run_dir, const ClosedLoopResult& r) {
  const Study& st = c.st;
  const std::optional<double> objective = ScoreOf(r.scores, st.objective);
  RunRecord rec;
  rec.kind = RunKind::kOptimize;
  rec.preset = r.bench.value("preset", c.preset.name);
  rec.detector = st.detector;
  rec.seed = st.seed;
  rec.scenes = st.scenes;
  rec.images = r.measures.images;
  rec.params_json = r.bench.at("params").dump();
  rec.params_id = p.id;
  rec.run_dir = run_dir.string();
  rec.note = "study " + st.name + ", set " + std::to_string(p.id) + (r.reference ? std::string(" (reference)") : "");
  rec.scores_json = r.scores.dump();
  rec.bench_json = r.bench.dump();
  rec.images_results = r.image_results;
  const std::optional<std::int64_t> finished = c.db.FinishClaim(p, rec, objective);
  if (!finished) {
    // This worker's lease ran out (it stalled past --lease-s) and another took the set
    // over: the other's result is the one recorded.
    WorkerEvent e;
    e.kind = WorkerEvent::Kind::kLeaseLost;
    e.set_id = p.id;
    Emit(c, e);
    return;
  }
  const std::int64_t run_id = *finished;
  ++c.res.ran;
  c.res.ran_ids.push_back(p.id);
  WorkerEvent e;
  e.kind = WorkerEvent::Kind::kDone;
  e.set_id = p.id;
  e.objective = objective;
  e.run_id = run_id;
  e.wall_s = r.wall_s;
  e.diff = DiffOf(p);
  Emit(c, e);
}

// One claimed set: the cheap tests, then the closed loop on the validation set.
void EvaluateSet(WorkerContext& c, const ParamSet& p, WorkerBar& bar) {
  Progress* set_bar = bar.Claim(c.res.ran);
  const std::string problem = ValidityProblem(c.st.detector, p.params_json);
  if (!problem.empty()) {
    bar.Finish(set_bar, 0);
    MarkSetInvalid(c, p.id, problem, WorkerEvent::Kind::kInvalid);
    return;
  }
  const fs::path run_dir = fs::path(c.st.dir) / "runs" / SetName(p.id);
  if (fs::exists(run_dir)) fs::remove_all(run_dir);  // an attempt that did not finish
  ClosedLoopOptions loop;
  loop.preset = c.preset;
  loop.detector = c.st.detector;
  loop.params_text = p.params_json;
  loop.scenes = c.st.scenes;
  loop.seed = static_cast<std::uint64_t>(c.st.seed);
  loop.threads = c.a.threads;
  loop.compute_vsd = c.vsd;
  loop.kind = "optimize";
  loop.bench_extra = {{"optimize", {{"study", c.st.name}, {"param_set", p.id}, {"objective", c.st.objective}}}};
  loop.library = &c.library;
  loop.reuse_dataset = c.st.dataset_dir;
  loop.progress = set_bar;
  ClosedLoopResult r;
  try {
    r = RunClosedLoop(loop, run_dir);
    bar.Finish(set_bar, c.st.scenes);
  } catch (const std::exception& e) {
    bar.Finish(set_bar, c.st.scenes);  // how far it got is unknown: the bar goes on
    std::string m = e.what();
    for (char& ch : m) {
      if (ch == '\n') ch = ' ';
    }
    MarkSetInvalid(c, p.id, m, WorkerEvent::Kind::kRunFailed);
    return;
  }
  RecordSet(c, p, run_dir, r);
}

// Renews the lease of the set being evaluated every lease_s / 3 from a thread of its own
// (with its own database connection: ExperimentDb is one per thread), so a set that runs
// longer than the lease is not taken over while its worker is alive.
class LeaseKeeper {
 public:
  LeaseKeeper(const std::string& db, const ParamSet& claim, double lease_s)
      : thread_([this, db, claim, lease_s] { Loop(db, claim, lease_s); }) {}
  ~LeaseKeeper() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }

 private:
  void Loop(const std::string& db_arg, const ParamSet& claim, double lease_s) {
    std::optional<ExperimentDb> db;
    std::unique_lock<std::mutex> lock(mu_);
    const auto period = std::chrono::duration<double>(lease_s / 3);
    while (!cv_.wait_for(lock, period, [this] { return stop_; })) {
      try {
        if (!db) db.emplace(OpenStudyDb(db_arg, false));
        if (!db->RenewLease(claim, lease_s)) return;  // lost: FinishClaim will say so
      } catch (const std::exception& e) {
        std::fprintf(stderr, "warning: set %lld: lease renewal failed: %s\n", static_cast<long long>(claim.id),
                     e.what());
        db.reset();  // reconnect next time
      }
    }
  }
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread thread_;
};

// An empty queue: refilled with neighbours when searching. True when there is work again.
bool RefillQueue(WorkerContext& c, const DetectorInfo& info, const NeighbourOptions& nopt) {
  if (!c.a.search) return false;
  WorkerEvent e;
  e.kind = WorkerEvent::Kind::kSearch;
  e.queued = QueueNeighbours(c.db, c.st, info, c.a.top, nopt, &e.from);
  if (e.queued == 0) return false;
  ++c.res.searches;
  Emit(c, e);
  return true;
}

}  // namespace

fs::path StudyDbPath(const std::string& db) {
  fs::path p = db.empty() ? DefaultExperimentDbPath() : fs::path(db);
  if (IsExperimentDbUrl(p.string())) return p;  // a PostgreSQL server
  return fs::absolute(p).lexically_normal();
}

ExperimentDb OpenStudyDb(const std::string& db, bool create) {
  ExperimentDbOptions o;
  o.create = create;
  return ExperimentDb::Open(StudyDbPath(db), o);
}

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

StudyInitResult InitStudy(const StudyInitOptions& a) {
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
  StudyInitResult res;
  res.dir = AbsDir(a.dir);
  res.db = StudyDbPath(a.db);
  ExperimentDb db = OpenStudyDb(a.db, true);
  Study st;
  st.name = a.study;
  st.detector = info.name;
  st.preset = StoredName(a.preset);
  st.scenes = a.scenes;
  st.seed = static_cast<std::int64_t>(a.seed);
  st.sensor = StoredName(a.sensor);
  st.objective = a.score;
  st.minimize = a.minimize || ScoreLowerIsBetter(a.score);
  st.dir = res.dir.string();
  st.dataset_dir = (res.dir / "validation" / "dataset").string();
  const std::optional<Study> existing = db.FindStudy(st.name);
  if (existing && existing->dir != st.dir) {
    throw std::invalid_argument("--study " + st.name + ": exists in " + res.db.string() + " with folder " +
                                existing->dir + " (not --dir " + st.dir + ")");
  }
  if (existing) db.CreateStudy(st);  // throws naming what differs
  const bool have_dataset = fs::is_directory(fs::path(st.dataset_dir) / "test") &&
                            fs::exists(fs::path(st.dataset_dir) / "camera.json");
  if (existing && have_dataset) {
    st = *existing;
    res.kept = true;
  } else {
    NoteReference(info);
    const ClosedLoopResult r = GenerateValidationSet(a, preset, sensor, st, res.dir);
    res.images = r.measures.images;
    res.wall_s = r.wall_s;
    st = db.CreateStudy(st);
  }
  WriteJsonAtomic(res.dir / "study.json", StudyJson(st, res.db));
  res.study = st;
  return res;
}

EnqueueResult EnqueueParamSets(const std::string& db_arg, const std::string& study,
                               const std::vector<std::string>& params_args, const std::vector<std::string>& grid_args) {
  ExperimentDb db = OpenStudyDb(db_arg, false);
  EnqueueResult res;
  res.study = db.GetStudy(study);
  const Study& st = res.study;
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
  for (std::size_t i = 0; i < sets.size(); ++i) {
    EnqueuedSet e;
    const std::string canonical =
        CanonicalQueuedParams(st.detector, sets[i].dump(), &e.invalid_reason, "parameter set " + std::to_string(i + 1));
    const std::int64_t id = db.Enqueue(st.detector, canonical, st.name, &e.inserted);
    e.set = db.GetParamSet(id);
    if (e.inserted) {
      ++res.added;
      res.invalid += !e.invalid_reason.empty();
    } else {
      ++res.existing;
    }
    res.sets.push_back(e);
  }
  return res;
}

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

StudyWorkerResult RunStudyWorker(const StudyWorkerOptions& a,
                                 const std::function<void(const Study&, const WorkerEvent&)>& on_event) {
  ExperimentDb db = OpenStudyDb(a.db, false);
  StudyWorkerResult res;
  res.study = db.GetStudy(a.study);
  const Study& st = res.study;
  const DetectorInfo& info = FindDetector(st.detector);
  if (!fs::is_directory(st.dataset_dir)) {
    throw std::invalid_argument("study " + st.name + ": validation dataset " + st.dataset_dir +
                                ": missing (rerun testbed optimize init with the same flags)");
  }
  const NeighbourOptions nopt = WorkerNeighbourOptions(a, info);
  const ScenePreset preset = FindPreset(st.preset);
  NoteReference(info);
  const ModelLibrary library = ModelLibrary::Default();
  const bool vsd = a.vsd || st.objective == "bop19_average_recall" || st.objective == "bop19_average_recall_vsd";
  WorkerContext c{a, db, st, preset, library, vsd, res, on_event};
  WorkerBar bar(db, st, a.max);
  const double t0 = NowMs();
  ClaimOptions claim;
  claim.lease_s = a.lease_s;
  // A Slurm task names its claims: "slurm-ARRAY_TASK" (as squeue shows it) or "slurm-JOB".
  const char* array_job = std::getenv("SLURM_ARRAY_JOB_ID");
  const char* array_task = std::getenv("SLURM_ARRAY_TASK_ID");
  if (array_job && array_task) {
    claim.worker = std::string("slurm-") + array_job + "_" + array_task;
  } else if (const char* job = std::getenv("SLURM_JOB_ID")) {
    claim.worker = std::string("slurm-") + job;
  }
  while (a.max == 0 || res.ran < a.max) {
    std::optional<ParamSet> p = db.ClaimNext(st.detector, st.name, claim);
    if (p) {
      LeaseKeeper keeper(StudyDbPath(a.db).string(), *p, a.lease_s);
      EvaluateSet(c, *p, bar);
      continue;
    }
    if (RefillQueue(c, info, nopt)) continue;
    double wait_s = a.poll_s;
    if (wait_s <= 0) {
      // Nothing queued: stay while other workers' sets run (one whose worker dies is taken
      // over when its lease runs out; with --search their results queue neighbours).
      const std::optional<double> lease_end_s = db.SecondsToLeaseEnd(st.detector, st.name);
      if (!lease_end_s) break;
      wait_s = std::min(2.0, std::max(0.05, *lease_end_s + 0.05));
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(wait_s));
  }
  bar.Done();
  res.wall_s = (NowMs() - t0) / 1000;
  res.best = db.BestParamSet(st.name);
  return res;
}

std::vector<std::int64_t> RequeueRunningSets(const std::string& db_arg, const std::string& study, Study* st) {
  ExperimentDb db = OpenStudyDb(db_arg, false);
  *st = db.GetStudy(study);
  ParamSetFilter f;
  f.study = st->name;
  f.status = ParamStatus::kRunning;
  std::vector<std::int64_t> ids;
  for (const ParamSet& p : db.ListParamSets(f)) {
    db.Requeue(p.id);
    ids.push_back(p.id);
  }
  return ids;
}

}  // namespace testbed
