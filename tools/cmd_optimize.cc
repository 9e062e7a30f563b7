// testbed optimize init|enqueue|work|status|requeue: parameter optimisation of a detector on one
// fixed validation set, the experiment runner of paper 003 (sections 3.4.3-3.4.4) over
// the experiment database (eval/experiment_db.h; tools/loop/study.h and tools/loop/optimizer.h).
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
//       changed at a time, tools/loop/optimizer.h; a set whose neighbours are all in the study
//       is passed over for the next best); it stops after --max experiments, or when
//       nothing new is left (--poll-s: waits for new sets instead).
//   testbed optimize status --study S [--json]
//       the sets best first: id, status, objective, parameters that differ from the
//       detector's defaults, run id; invalid ones with their reason.
//   testbed optimize requeue --study S
//       sets left running by a killed worker back to queued (no worker may be running).
// The database is --db, else env TESTBED_DB, else ./experiments.sqlite: an SQLite file
// (one machine) or postgresql://user@host:port/dbname (workers on several machines).
#include <cstdio>
#include <iostream>
#include <map>

#include "tools/cli_common.h"
#include "tools/commands.h"
#include "tools/loop/study.h"

namespace testbed {
namespace {

using nlohmann::json;

std::string Fmt4(std::optional<double> v) {
  if (!v) return "-";
  char b[32];
  std::snprintf(b, sizeof(b), "%.4f", *v);
  return b;
}

int Init(const StudyInitOptions& a) {
  const StudyInitResult r = InitStudy(a);
  const Study& st = r.study;
  if (r.kept) {
    std::printf("study %s exists (same spec): validation set %s kept\n", st.name.c_str(), st.dataset_dir.c_str());
  }
  std::printf("study %s: detector %s, validation set %s -> %s%s; objective %s (%s); database %s\n",
              st.name.c_str(), st.detector.c_str(), ValidationText(st).c_str(), st.dataset_dir.c_str(),
              r.images > 0 ? (" (" + std::to_string(r.images) + " images, " + Fmt4(r.wall_s) + " s)").c_str() : "",
              st.objective.c_str(), st.minimize ? "lower is better" : "higher is better", r.db.c_str());
  std::cout << json{{"study", st.name}, {"dir", st.dir}, {"dataset", st.dataset_dir}, {"db", r.db.string()},
                    {"study_json", (r.dir / "study.json").string()}}
                   .dump()
            << "\n";
  return 0;
}

int Enqueue(const std::string& study_name, const std::string& db_arg, const std::vector<std::string>& params_args,
            const std::vector<std::string>& grid_args) {
  const EnqueueResult r = EnqueueParamSets(db_arg, study_name, params_args, grid_args);
  json ids = json::array();
  for (const EnqueuedSet& e : r.sets) {
    const ParamSet& p = e.set;
    ids.push_back(p.id);
    if (e.inserted) {
      std::printf("queued set %lld: %s%s\n", static_cast<long long>(p.id), DiffOf(p).dump().c_str(),
                  e.invalid_reason.empty() ? "" : ("  (will be marked invalid: " + e.invalid_reason + ")").c_str());
    } else {
      std::printf("set %lld already in study %s (%s): %s\n", static_cast<long long>(p.id), r.study.name.c_str(),
                  ParamStatusName(p.status), DiffOf(p).dump().c_str());
    }
  }
  std::printf("study %s: %zu sets given, %d queued, %d already in the study%s\n", r.study.name.c_str(),
              r.sets.size(), r.added, r.existing,
              r.invalid ? (", " + std::to_string(r.invalid) + " of the new ones fail validation").c_str() : "");
  std::cout << json{{"study", r.study.name}, {"given", r.sets.size()}, {"queued", r.added}, {"existing", r.existing},
                    {"ids", ids}}
                   .dump()
            << "\n";
  return 0;
}

// One line per worker event, flushed (workers run for hours).
void PrintWorkerEvent(const Study& st, const WorkerEvent& e) {
  switch (e.kind) {
    case WorkerEvent::Kind::kSearch: {
      std::string f;
      for (std::int64_t id : e.from) f += (f.empty() ? "" : ", ") + std::to_string(id);
      std::printf("search: queued %d neighbours of set%s %s (the best with unexplored neighbours)\n", e.queued,
                  e.from.size() > 1 ? "s" : "", f.c_str());
      break;
    }
    case WorkerEvent::Kind::kInvalid:
      std::printf("set %lld: invalid: %s\n", static_cast<long long>(e.set_id), e.reason.c_str());
      break;
    case WorkerEvent::Kind::kRunFailed:
      std::printf("set %lld: run failed, marked invalid: %s\n", static_cast<long long>(e.set_id), e.reason.c_str());
      break;
    case WorkerEvent::Kind::kLeaseLost:
      std::printf("set %lld: lease lost (another worker took the set over); this result is not recorded\n",
                  static_cast<long long>(e.set_id));
      break;
    case WorkerEvent::Kind::kDone:
      std::printf("set %lld: %s %s (run %lld, %.2f s) %s%s\n", static_cast<long long>(e.set_id),
                  st.objective.c_str(), Fmt4(e.objective).c_str(), static_cast<long long>(e.run_id), e.wall_s,
                  e.diff.dump().c_str(),
                  e.objective ? "" : "  (the objective is absent from SCORES.json: it does not apply)");
      break;
  }
  std::fflush(stdout);
}

int Work(const StudyWorkerOptions& a) {
  const StudyWorkerResult r = RunStudyWorker(a, PrintWorkerEvent);
  const Study& st = r.study;
  const std::optional<ParamSet>& best = r.best;
  if (best) {
    std::printf("best: set %lld %s %s %s (run %s); this worker: %d run, %d invalid, %.1f s\n",
                static_cast<long long>(best->id), st.objective.c_str(), Fmt4(best->objective).c_str(),
                DiffOf(*best).dump().c_str(), best->run_id ? std::to_string(*best->run_id).c_str() : "-", r.ran,
                r.invalid, r.wall_s);
  } else {
    std::printf("best: none yet (no set of study %s is done); this worker: %d run, %d invalid, %.1f s\n",
                st.name.c_str(), r.ran, r.invalid, r.wall_s);
  }
  json j = {{"study", st.name}, {"ran", r.ran_ids}, {"invalid", r.invalid_ids}, {"searches", r.searches},
            {"wall_s", r.wall_s}};
  if (best) {
    j["best"] = {{"id", best->id}, {"objective", *best->objective}, {"params", json::parse(best->params_json)},
                 {"params_diff", DiffOf(*best)}, {"run_id", best->run_id ? json(*best->run_id) : json()}};
  }
  std::cout << j.dump() << "\n";
  return 0;
}

int Status(const std::string& study_name, const std::string& db_arg, bool as_json) {
  ExperimentDb db = OpenStudyDb(db_arg, false);
  const Study st = db.GetStudy(study_name);
  const std::vector<ParamSet> ranked = db.RankedParamSets(st.name);
  std::map<std::string, int> counts;
  for (const ParamSet& p : ranked) ++counts[ParamStatusName(p.status)];
  if (as_json) {
    // The study's own fields as the study folder records them, plus the queue.
    json j = StudyJson(st, StudyDbPath(db_arg));
    for (const char* k : {"kind", "db", "detector_defaults", "created_utc"}) j.erase(k);
    j["counts"] = counts;
    j["sets"] = ParamSetsJson(ranked);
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

int Requeue(const std::string& study_name, const std::string& db_arg) {
  Study st;
  const std::vector<std::int64_t> ids = RequeueRunningSets(db_arg, study_name, &st);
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

  StudyInitOptions ia;
  CLI::App* init = app.add_subcommand("init", "make a study and generate its validation set once into DIR");
  init->add_option("--study", ia.study, "study name (letters, digits, _ - .)")->required();
  init->add_option("--preset", ia.preset, "scene preset of the validation set (name or JSON file)")->required();
  init->add_option("--detector", ia.detector, "detector whose parameters are optimised")->required();
  init->add_option("--scenes", ia.scenes, "scenes of the validation set")->required()->check(CLI::Range(1, 1000000));
  init->add_option("--seed", ia.seed, "seed of the validation set (scene i uses SceneSeed(seed, i))")
      ->check(SeedValue())
      ->required();
  init->add_option("--sensor", ia.sensor, "sensor model for every camera (name or file; default: each camera's own)");
  init->add_option("--score", ia.score, "objective: a score key of SCORES.json (flattened keys allowed)")
      ->capture_default_str();
  init->add_flag("--minimize", ia.minimize, "lower objective is better (automatic for fppi and times)");
  init->add_option("--dir", ia.dir, "study folder: validation/dataset, runs/, study.json")->required();
  init->add_option("--db", db, "experiment database: an SQLite file (created if missing) or a postgresql:// URL");
  AddThreadsFlag(*init, ia.threads);

  std::string study;
  std::vector<std::string> params_args, grid_args;
  CLI::App* enqueue = app.add_subcommand("enqueue", "queue parameter sets: every --params base x the --grid");
  enqueue->add_option("--study", study, "study name")->required();
  enqueue->add_option("--params", params_args, "base set: JSON object text or a file (repeatable; default {})");
  enqueue->add_option("--grid", grid_args, "KEY=a:b:step or KEY=v1,v2,... (repeatable: a cartesian grid)");
  enqueue->add_option("--db", db, "experiment database: an SQLite file or a postgresql:// URL");

  StudyWorkerOptions wa;
  bool idle_exit = false;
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
  CLI::Option* idle = work->add_flag("--idle-exit", idle_exit, "exit when nothing is queued (the default)");
  work->add_option("--poll-s", wa.poll_s, "when idle, poll the database every S seconds instead of exiting")
      ->check(CLI::Range(0.01, 86400.0))
      ->excludes(idle);
  work->add_flag("--vsd", wa.vsd, "compute VSD even when the objective does not need it");
  work->add_option("--lease-s", wa.lease_s,
                   "a claimed set's lease (renewed while it runs): a killed worker's set is claimed again "
                   "this long after its last renewal")
      ->check(CLI::Range(0.5, 86400.0))
      ->capture_default_str();
  work->add_option("--db", db, "experiment database: an SQLite file or a postgresql:// URL");
  AddThreadsFlag(*work, wa.threads);

  bool as_json = false;
  CLI::App* status = app.add_subcommand("status", "the sets of a study, best first");
  status->add_option("--study", study, "study name")->required();
  status->add_option("--db", db, "experiment database: an SQLite file or a postgresql:// URL");
  status->add_flag("--json", as_json, "print JSON instead of a table");

  CLI::App* requeue = app.add_subcommand(
      "requeue", "put a study's running sets back in the queue (after a worker was killed; run it only "
                 "while no worker of the study is running)");
  requeue->add_option("--study", study, "study name")->required();
  requeue->add_option("--db", db, "experiment database: an SQLite file or a postgresql:// URL");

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
