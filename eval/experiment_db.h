#pragma once
// The experiment database: one SQLite file (one machine) or a PostgreSQL database (studies
// across machines; a postgresql:// URL) that records every bench / eval / sweep /
// optimize / experiment run (what ran, with which parameters, its scores and per-image
// results), the parameter-optimisation studies and the queue of parameter sets that
// their workers (`testbed optimize work`) go through.
//
// Tables (schema version 3; `schema_version` records it and Open() migrates older files):
//   runs          id, created_utc, kind (bench|eval|sweep|optimize|experiment), preset,
//                 detector, seed, scenes, images, params_id -> param_sets, run_dir, git
//                 (free text, as the run folder gives it; never computed here), note,
//                 scores_json, bench_json
//   studies       name (primary key), detector, validation_json (the fixed validation
//                 set: {"preset", "scenes", "seed", "sensor"}), objective (a flattened
//                 score key, e.g. success_rate), goal max|min, dataset_dir (the
//                 validation dataset, generated once), dir (the study folder),
//                 created_utc
//   param_sets    id, study ('' outside a study), detector, params_json (canonical:
//                 sorted keys, compact), hash (SHA-1 of params_json), status
//                 queued|running|done|invalid, note, run_id, objective (the study's
//                 objective once done; NULL when the score is absent), created_utc,
//                 updated_utc, lease_until (seconds since 1970 on the database's clock:
//                 a running set whose lease ran out is claimed again), worker (the
//                 claim: "host/pid/nonce/N"), attempts (claims so far);
//                 UNIQUE(study, detector, hash): a set is queued, done or invalid once
//                 per study
//   scores        run_id, key, value: every number of SCORES.json, breakdowns flattened
//                 with dots ("bop19_average_recall", "breakdowns.object.3.recall",
//                 "detector_stats.inliers_refine_mean")
//   image_results run_id, scene_id, im_id, time_s, n_estimates, max_score, mean_score
// Version 1 files (no studies, no study / objective columns, kinds bench|eval|sweep)
// are migrated in place: every row is kept, old sets get study ''. Version 2 files gain
// the lease columns (a set left running by an older testbed is claimable).
//
// Backends (Open's argument): a file path is SQLite, the embedded default, for ONE
// machine: several processes on it may share the file, but not machines over a network
// file system (SQLite's locks do not hold there: the file corrupts). A URL
// postgresql://user@host:port/dbname (any libpq connection URI; postgres:// too) is a
// PostgreSQL server, for studies whose workers run on several machines; its tables are
// made on first use. Built only when CMake found libpq (ExperimentDbHasPostgres()).
//
// Concurrency: every write is one transaction (SQLite: WAL journal, busy timeout
// (default 30 s), BEGIN IMMEDIATE; PostgreSQL: row locks). ClaimNext is one statement
// in one transaction (UPDATE ... WHERE id = (SELECT ... FOR UPDATE SKIP LOCKED LIMIT 1)
// RETURNING ...): of several workers each gets another set. A claim is a lease: the
// worker renews it while it runs (RenewLease); a set whose worker died is claimed again
// once its lease has run out; FinishClaim records the run and marks the set done only
// while the claim still holds it, so a finished set is written once.
//
//   ExperimentDb db = ExperimentDb::Open("experiments.sqlite");
//   std::int64_t id = RecordRun("experiments.sqlite", "out/bench_ppf");  // from a run folder
//   for (const RunRow& r : db.ListRuns({.detector = "ppf"})) ...
//
//   db.Enqueue("ppf", R"({"step": 0.05})", "ppf_study");     // optimiser: fill the queue
//   while (std::optional<ParamSet> p = db.ClaimNext("ppf", "ppf_study")) {
//     ... run it; db.MarkDone(p->id, run_id, objective) or db.MarkInvalid(p->id, "why") ...
//   }
//
// Errors: ExperimentDbError naming the database file (and the run folder's file and
// field in RecordRun). Not thread-safe: one ExperimentDb per thread (open it again).
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "eval/results_io.h"
#include "core/sha1.h"

namespace testbed {

class ExperimentDbError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr int kExperimentDbSchemaVersion = 3;

enum class RunKind { kBench, kEval, kSweep, kOptimize, kExperiment };
// "bench", "eval", "sweep", "optimize" (a parameter set of a study on its validation
// set), "experiment" (`testbed experiment`)
const char* RunKindName(RunKind kind);
RunKind ParseRunKind(const std::string& name);  // throws std::invalid_argument

enum class ParamStatus { kQueued, kRunning, kDone, kInvalid };
const char* ParamStatusName(ParamStatus status);  // "queued", "running", "done", "invalid"
ParamStatus ParseParamStatus(const std::string& name);

// Per image of a run: from the results CSV (and bench.json's time list).
struct ImageResultRow {
  int scene_id = 0;
  int im_id = 0;
  double time_s = -1;    // wall time of the detector on the image; < 0 unknown
  int n_estimates = 0;   // estimates the detector gave for the image
  double max_score = 0;  // of those estimates (0 when none)
  double mean_score = 0;
};

// What AddRun inserts. Optional fields left empty are stored as NULL.
struct RunRecord {
  RunKind kind = RunKind::kBench;
  std::string created_utc;  // ISO 8601 "2024-05-01T12:00:00Z"; empty: now
  std::string preset;
  std::string detector;
  std::optional<std::int64_t> seed;
  std::optional<int> scenes;
  std::optional<int> images;
  std::string params_json;  // a JSON object; empty: none. Linked to (detector, params).
  // Links the run to this existing parameter set instead (an optimiser's claimed set, of
  // its study); params_json is then kept in bench_json only.
  std::optional<std::int64_t> params_id;
  std::string run_dir;
  std::string git;
  std::string note;
  std::string scores_json = "{}";  // SCORES.json text (an object)
  std::string bench_json;          // bench.json text; empty when absent
  std::vector<ImageResultRow> images_results;
};

struct RunRow {
  std::int64_t id = 0;
  std::string created_utc;
  RunKind kind = RunKind::kBench;
  std::string preset, detector;
  std::optional<std::int64_t> seed;
  std::optional<int> scenes, images;
  std::optional<std::int64_t> params_id;
  std::string params_json;  // canonical; empty when none
  std::string study;        // of the linked parameter set; empty when none
  std::string run_dir, git, note;
  std::string scores_json, bench_json;
  std::map<std::string, double> scores;  // the scores table of the run (flattened)
};

struct RunFilter {
  std::string detector;  // empty: any
  std::string preset;    // empty: any
  std::optional<RunKind> kind;
  int limit = 0;  // 0: all; otherwise the newest `limit` runs
};

struct ParamSet {
  std::int64_t id = 0;
  std::string study;  // empty: not in a study
  std::string detector;
  std::string params_json;  // canonical
  std::string hash;         // SHA-1 hex of params_json
  ParamStatus status = ParamStatus::kQueued;
  std::string note;  // MarkInvalid's reason
  std::optional<std::int64_t> run_id;
  std::optional<double> objective;  // the study's objective once done
  std::string created_utc, updated_utc;
  std::string worker;                   // the claim that last took it ("" never claimed)
  int attempts = 0;                     // times it was claimed
  std::optional<double> lease_until_s;  // running: its lease's end (s since 1970, db clock)
};

struct ClaimOptions {
  double lease_s = 600;  // the claim holds the set this long unless renewed
  std::string worker;    // prefix of the claim's name (e.g. a Slurm job id); may be empty
};

struct ParamSetFilter {
  std::string study;     // empty: any
  std::string detector;  // empty: any
  std::optional<ParamStatus> status;
};

// A parameter-optimisation study: one detector, one fixed validation set (generated
// once into dataset_dir), one objective.
struct Study {
  std::string name;      // [A-Za-z0-9_.-]+
  std::string detector;
  std::string preset;    // the validation set: preset name (or file), scenes, seed, sensor
  int scenes = 0;
  std::int64_t seed = 0;
  std::string sensor;    // empty: each camera's own
  std::string objective = "success_rate";  // flattened score key of SCORES.json
  bool minimize = false;                   // goal: true for fppi, times
  std::string dataset_dir;                 // the validation dataset (absolute)
  std::string dir;                         // the study folder (absolute)
  std::string created_utc;
  // {"preset", "scenes", "seed", "sensor"} canonical, as stored.
  std::string ValidationJson() const;
};

struct ExperimentDbOptions {
  int busy_timeout_ms = 30000;  // how long a writer waits for another's lock
  bool create = true;           // false: a missing file is an error
};

class ExperimentDb {
 public:
  // Opens (creating when allowed) and migrates the schema to kExperimentDbSchemaVersion.
  // `path`: an SQLite file, or a postgresql:// URL (the server's database must exist;
  // its tables are made when missing and create is set). Throws ExperimentDbError
  // "<path>: ..." (missing file with create = false, not a database, a schema newer
  // than this build, a server that cannot be reached; a URL's password is not shown).
  static ExperimentDb Open(const std::filesystem::path& path, const ExperimentDbOptions& options = {});

  ExperimentDb(ExperimentDb&&) noexcept;
  ExperimentDb& operator=(ExperimentDb&&) noexcept;
  ~ExperimentDb();

  const std::filesystem::path& Path() const;
  int SchemaVersion() const;

  // Inserts the run, its flattened scores and image results in one transaction; links
  // params to param_sets (inserted as done when new). Throws ExperimentDbError on a
  // malformed scores_json / params_json.
  std::int64_t AddRun(const RunRecord& run);
  std::vector<RunRow> ListRuns(const RunFilter& filter = {}) const;  // ascending id
  std::optional<RunRow> FindRun(std::int64_t id) const;
  RunRow GetRun(std::int64_t id) const;  // throws ExperimentDbError "run N is not in ..."
  std::vector<ImageResultRow> ImageResults(std::int64_t run_id) const;  // (scene, im) order

  // Studies. CreateStudy inserts the study, or returns the stored one when a study of
  // that name exists with the same detector, validation set and objective (so `init`
  // can be rerun); otherwise throws ExperimentDbError naming what differs. created_utc
  // empty: now.
  Study CreateStudy(const Study& study);
  std::optional<Study> FindStudy(const std::string& name) const;
  Study GetStudy(const std::string& name) const;  // throws "study 'X' is not in FILE (...)"
  std::vector<Study> ListStudies() const;         // by name

  // Parameter-set queue. Enqueue canonicalises params_json (throws on non-objects) and
  // returns the id of the (study, detector, hash) row, inserting it as queued when new
  // (an existing row keeps its status); *inserted says which. A non-empty study must
  // exist and be of `detector`.
  std::int64_t Enqueue(const std::string& detector, const std::string& params_json,
                       const std::string& study = "", bool* inserted = nullptr);
  // The oldest queued set, or running set whose lease ran out (of `detector` / `study`,
  // or any when empty), atomically set running under a new claim (ParamSet::worker) and
  // a lease of options.lease_s: of several processes claiming at once each gets another
  // set. nullopt when there is none.
  std::optional<ParamSet> ClaimNext(const std::string& detector = "", const std::string& study = "");
  std::optional<ParamSet> ClaimNext(const std::string& detector, const std::string& study,
                                    const ClaimOptions& options);
  // Extends the claim's lease to now + lease_s; false when the claim no longer holds the
  // set (its lease ran out and another worker took it, or it was finished / requeued).
  bool RenewLease(const ParamSet& claim, double lease_s);
  // In one transaction, while `claim` (from ClaimNext) still holds the set: the run added
  // (linked to the set) and the set marked done with its objective. nullopt, nothing
  // written, when the claim was lost.
  std::optional<std::int64_t> FinishClaim(const ParamSet& claim, const RunRecord& run,
                                          std::optional<double> objective);
  // Running sets (of detector / study): nullopt when none; else seconds until the
  // soonest lease runs out (<= 0: claimable now).
  std::optional<double> SecondsToLeaseEnd(const std::string& detector = "", const std::string& study = "") const;
  void MarkDone(std::int64_t param_id, std::optional<std::int64_t> run_id = std::nullopt,
                std::optional<double> objective = std::nullopt);
  void MarkInvalid(std::int64_t param_id, const std::string& reason);
  // A running set back to queued (a worker that gave up on it).
  void Requeue(std::int64_t param_id);
  ParamSet GetParamSet(std::int64_t param_id) const;  // throws when absent
  std::vector<ParamSet> ListParamSets(const std::string& detector = "",
                                      std::optional<ParamStatus> status = std::nullopt) const;
  std::vector<ParamSet> ListParamSets(const ParamSetFilter& filter) const;  // ascending id
  // The study's sets best first: done ones by objective (the study's goal; ties: lower
  // id first), done without an objective, running, queued, invalid (each by id).
  std::vector<ParamSet> RankedParamSets(const std::string& study) const;
  // The best done set with an objective; nullopt when there is none.
  std::optional<ParamSet> BestParamSet(const std::string& study) const;

 private:
  struct Impl;
  explicit ExperimentDb(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Where commands keep the database unless told: env TESTBED_DB (a file or a
// postgresql:// URL), else ./experiment.sqlite.
std::filesystem::path DefaultExperimentDbPath();
// `location` is a PostgreSQL URL (postgresql:// or postgres://), not a file path.
bool IsExperimentDbUrl(const std::string& location);
// This build has the PostgreSQL backend (libpq found at configure time).
bool ExperimentDbHasPostgres();

// Adds pose estimates to per-image rows keyed by (scene_id, im_id) (a row is made for an
// image that has none): n_estimates, max_score, mean_score, and time_s from the
// estimates' time column when it is known (>= 0). Shared by RecordRun and the closed loop.
void AddEstimatesToImageResults(const std::vector<PoseEstimate>& estimates,
                                std::map<std::pair<int, int>, ImageResultRow>* rows);

// Reads a run folder and adds it to the database at db_path (created if missing):
//   run_dir/SCORES.json   required: the scores (an object)
//   run_dir/bench.json    optional: kind (default bench; eval without bench.json),
//                         preset, detector, params, seed, scenes, images,
//                         time_per_image_s (list, image order), git, note, dataset,
//                         optimize.param_set (an optimiser's run: linked to that set)
//   run_dir/results.csv   optional: per-image estimate counts, scores and times
//   run_dir/dataset/      optional (or bench.json "dataset"): the image list, so
//                         images without estimates are recorded too
// Returns the run id. Errors name the file and field, e.g.
//   "out/run/bench.json: /seed: must be an integer, got \"x\"".
std::int64_t RecordRun(const std::filesystem::path& db_path, const std::filesystem::path& run_dir);

// JSON text -> canonical form (keys sorted, compact, numbers in shortest round-trip
// form). Throws std::invalid_argument naming `what` on a parse error.
std::string CanonicalJson(const std::string& json_text, const std::string& what = "JSON");

}  // namespace testbed
