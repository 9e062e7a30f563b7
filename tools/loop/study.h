#pragma once
// A parameter-optimisation study over the experiment database, the library behind `testbed
// optimize` (paper 003, sections 3.4.3-3.4.4): the study made with its validation set
// generated once, parameter sets queued, the worker that evaluates them (and, searching,
// queues the neighbours of the best ones), and the sets left running queued again.
// Parameter sets, neighbours and objectives: tools/loop/optimizer.h.
//
//   StudyInitOptions io; io.study = "s"; io.preset = "tiny_test"; io.detector = "gt-perturbed";
//   io.scenes = 2; io.dir = "study";
//   StudyInitResult ir = InitStudy(io);                 // DIR/validation/dataset, DIR/study.json
//   EnqueueResult er = EnqueueParamSets(db, "s", {"{}"}, {"trans_noise_m=0.01,0.02"});
//   StudyWorkerOptions wo; wo.study = "s"; wo.search = true;
//   StudyWorkerResult wr = RunStudyWorker(wo, [](const Study& st, const WorkerEvent& e) { ... print ... });
//
// The worker claims the next queued set (atomically: several workers on one database never
// run a set twice; the claim is a lease the worker renews while it runs, so the set of a
// worker that died is claimed again when the lease runs out), runs the cheap validity tests (parameters parse, the detector can be
// constructed; a failing set is marked invalid with the reason and skipped), evaluates a
// valid one on the study's validation set (closed loop with reuse_dataset; run folder
// DIR/runs/set_NNNNNN, run kind "optimize"), records the run linked to the set with its
// objective, and marks it done. With `search` an empty queue is refilled with the
// neighbours of the `top` best done sets (QueueNeighbours); it stops after `max`
// experiments, or when nothing new is left and no other worker's set is running (poll_s >
// 0: waits for new sets instead). A run is recorded and its set marked done in one
// transaction, only while this worker's claim holds the set (written once).
// The database is `db`, else env TESTBED_DB, else ./experiments.sqlite.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "detectors/detector.h"
#include "eval/experiment_db.h"
#include "tools/loop/optimizer.h"

namespace testbed {

// The database of a study command: a file (absolute) or a postgresql:// URL (as given);
// "" = DefaultExperimentDbPath().
std::filesystem::path StudyDbPath(const std::string& db);
ExperimentDb OpenStudyDb(const std::string& db, bool create);

// A flattened score key ("success_rate", "detector_stats.recognition.mean_refine_inliers")
// of a SCORES.json; booleans as 0 / 1; nullopt when absent or not a number.
std::optional<double> ScoreOf(const nlohmann::json& scores, const std::string& key);
// The parameters of a set that differ from its detector's defaults (the text when not JSON).
nlohmann::json DiffOf(const ParamSet& p);
// "preset P, N scenes, seed K[, sensor S]".
std::string ValidationText(const Study& st);
// DIR/study.json: the study's name, database, detector, validation set and objective.
nlohmann::json StudyJson(const Study& st, const std::filesystem::path& db);

struct StudyInitOptions {
  std::string study, preset, detector, sensor, score = "success_rate", dir, db;
  int scenes = 0, threads = 0;
  std::uint64_t seed = 0;
  bool minimize = false;
};
struct StudyInitResult {
  Study study;
  std::filesystem::path db, dir;
  bool kept = false;  // the study existed with the same spec and its validation set was kept
  int images = 0;     // of a newly generated validation set
  double wall_s = 0;
};
// Makes the study (or checks an existing one has the same spec) and generates its
// validation set once (closed loop with the `null` detector); writes DIR/study.json.
// Throws std::invalid_argument naming the flag.
StudyInitResult InitStudy(const StudyInitOptions& options);

struct EnqueuedSet {
  ParamSet set;
  bool inserted = false;
  std::string invalid_reason;  // a new set that will be marked invalid
};
struct EnqueueResult {
  Study study;
  std::vector<EnqueuedSet> sets;  // in grid order
  int added = 0, existing = 0, invalid = 0;
};
// Every base (JSON text or a file, ReadParamsArg; none: {}) with the grid (--grid axes)
// laid over it, canonicalised and queued once per study.
EnqueueResult EnqueueParamSets(const std::string& db, const std::string& study,
                               const std::vector<std::string>& params_args, const std::vector<std::string>& grid_args);

// Queues the new neighbours of the `top` best done sets that still have new ones: down
// the ranking, a set whose neighbours are all in the study already is passed over (so a
// plateau of equal objectives does not end the search while a set on it has unexplored
// neighbours). Returns how many were queued (the sets they came from in *from); 0 when
// every done set's neighbourhood is explored.
int QueueNeighbours(ExperimentDb& db, const Study& st, const DetectorInfo& info, int top,
                    const NeighbourOptions& nopt, std::vector<std::int64_t>* from);

struct StudyWorkerOptions {
  std::string study, db;
  int max = 0, top = 3, threads = 0;
  bool search = false, vsd = false;
  double poll_s = 0;
  // A claimed set's lease: renewed every lease_s / 3 while it runs; a set whose worker
  // died is claimed again lease_s after its last renewal.
  double lease_s = 300;
  std::vector<std::string> search_keys, freeze, candidates;
};

// What the worker did, as it happens (the command prints one line per event).
struct WorkerEvent {
  // kLeaseLost: this worker's lease ran out and another worker took the set over (its
  // result is not recorded by this one).
  enum class Kind { kSearch, kInvalid, kRunFailed, kDone, kLeaseLost };
  Kind kind = Kind::kDone;
  std::int64_t set_id = 0;
  std::string reason;                  // kInvalid / kRunFailed
  int queued = 0;                      // kSearch: neighbours queued
  std::vector<std::int64_t> from;      // kSearch: of these sets
  std::optional<double> objective;     // kDone
  std::int64_t run_id = 0;             // kDone
  double wall_s = 0;                   // kDone: the run's
  nlohmann::json diff;                 // kDone: DiffOf the set
};

struct StudyWorkerResult {
  Study study;
  int ran = 0, invalid = 0, searches = 0;
  nlohmann::json ran_ids = nlohmann::json::array(), invalid_ids = nlohmann::json::array();
  double wall_s = 0;
  std::optional<ParamSet> best;
};
// The worker loop (see the header comment). Throws std::invalid_argument on bad options.
StudyWorkerResult RunStudyWorker(const StudyWorkerOptions& options,
                                 const std::function<void(const Study&, const WorkerEvent&)>& on_event);

// Sets left running by a worker that was killed go back to the queue; their ids.
std::vector<std::int64_t> RequeueRunningSets(const std::string& db, const std::string& study, Study* st);

}  // namespace testbed
