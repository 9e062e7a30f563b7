// The experiment database over SQLite or PostgreSQL (see experiment_db.h; the backend
// interface is eval/experiment_db_sql.h, PostgreSQL's side eval/experiment_db_pg.cc).
#include "eval/experiment_db.h"

#include <unistd.h>

#include <sqlite3.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <type_traits>

#include "core/json_reader.h"
#include "eval/experiment_db_sql.h"
#include "eval/results_io.h"
#include "sim/bop_dataset.h"

namespace testbed {
namespace {

using json = nlohmann::json;


std::string UtcNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// --------------------------------------------------------------------------- SQLite

class SqliteStatement : public db_sql::Statement {
 public:
  SqliteStatement(sqlite3* db, const std::string& sql, const std::string& db_name) : db_(db), name_(db_name) {
    if (sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt_, nullptr) != SQLITE_OK) {
      throw ExperimentDbError(name_ + ": SQL prepare failed: " + sqlite3_errmsg(db) + " in: " + sql);
    }
  }
  ~SqliteStatement() override { sqlite3_finalize(stmt_); }

  void BindInt(int i, std::int64_t v) override { Check(sqlite3_bind_int64(stmt_, i, v)); }
  void BindDouble(int i, double v) override { Check(sqlite3_bind_double(stmt_, i, v)); }
  void BindText(int i, const std::string& v) override {
    Check(sqlite3_bind_text(stmt_, i, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  }
  void BindNull(int i) override { Check(sqlite3_bind_null(stmt_, i)); }
  bool Step() override {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw ExperimentDbError(name_ + ": " + sqlite3_errmsg(db_));
  }
  void Reset() override { sqlite3_reset(stmt_); }
  bool IsNull(int c) const override { return sqlite3_column_type(stmt_, c) == SQLITE_NULL; }
  std::int64_t Int(int c) const override { return sqlite3_column_int64(stmt_, c); }
  double Double(int c) const override { return sqlite3_column_double(stmt_, c); }
  std::string Text(int c) const override {
    const unsigned char* p = sqlite3_column_text(stmt_, c);
    return p ? std::string(reinterpret_cast<const char*>(p), sqlite3_column_bytes(stmt_, c)) : std::string();
  }

 private:
  void Check(int rc) {
    if (rc != SQLITE_OK) throw ExperimentDbError(name_ + ": SQL bind failed: " + sqlite3_errmsg(db_));
  }
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
  std::string name_;
};

class SqliteConnection : public db_sql::Connection {
 public:
  SqliteConnection(sqlite3* db, const std::string& name) : db_(db), name_(name) {}
  ~SqliteConnection() override {
    if (db_) sqlite3_close_v2(db_);
  }
  void Exec(const std::string& sql) override {
    char* err = nullptr;
    if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
      const std::string msg = err ? err : sqlite3_errmsg(db_);
      sqlite3_free(err);
      throw ExperimentDbError(name_ + ": " + msg);
    }
  }
  std::unique_ptr<db_sql::Statement> Prepare(const std::string& sql) override {
    return std::make_unique<SqliteStatement>(db_, sql, name_);
  }
  void Begin() override { Exec("BEGIN IMMEDIATE"); }
  void Rollback() noexcept override { sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr); }
  std::int64_t Changes() const override { return sqlite3_changes(db_); }
  const char* NowEpochSql() const override { return "((julianday('now') - 2440587.5) * 86400.0)"; }
  const char* ForUpdateSql(bool) const override { return ""; }

 private:
  sqlite3* db_;
  std::string name_;
};

// A statement of either backend, with chained binds (values and optionals).
class Stmt {
 public:
  explicit Stmt(std::unique_ptr<db_sql::Statement> s) : s_(std::move(s)) {}

  Stmt& Bind(int i, std::int64_t v) { return s_->BindInt(i, v), *this; }
  Stmt& Bind(int i, int v) { return s_->BindInt(i, v), *this; }
  Stmt& Bind(int i, double v) { return s_->BindDouble(i, v), *this; }
  Stmt& Bind(int i, const std::string& v) { return s_->BindText(i, v), *this; }
  Stmt& BindNull(int i) { return s_->BindNull(i), *this; }
  template <typename T>
  Stmt& Bind(int i, const std::optional<T>& v) {
    return v ? Bind(i, *v) : BindNull(i);
  }
  // Text bound as NULL when empty.
  Stmt& BindText(int i, const std::string& v) { return v.empty() ? BindNull(i) : Bind(i, v); }

  // true while a row is available.
  bool Step() { return s_->Step(); }
  // Steps to the end and resets, so the statement can be bound and run again.
  void Run() {
    while (Step()) {
    }
    Reset();
  }
  void Reset() { s_->Reset(); }
  bool IsNull(int c) const { return s_->IsNull(c); }
  std::int64_t Int(int c) const { return s_->Int(c); }
  double Double(int c) const { return s_->Double(c); }
  std::string Text(int c) const { return s_->Text(c); }
  std::optional<std::int64_t> OptInt(int c) const {
    return IsNull(c) ? std::nullopt : std::optional<std::int64_t>(Int(c));
  }
  std::optional<double> OptDouble(int c) const {
    return IsNull(c) ? std::nullopt : std::optional<double>(Double(c));
  }

 private:
  std::unique_ptr<db_sql::Statement> s_;
};

// Schema migrations: kMigrations[i] takes a database from version i to i + 1.
const char* const kMigrations[] = {
    R"sql(
CREATE TABLE param_sets (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  detector TEXT NOT NULL,
  params_json TEXT NOT NULL,
  hash TEXT NOT NULL,
  status TEXT NOT NULL DEFAULT 'queued' CHECK (status IN ('queued','running','done','invalid')),
  note TEXT,
  run_id INTEGER,
  created_utc TEXT NOT NULL,
  updated_utc TEXT NOT NULL,
  UNIQUE (detector, hash)
);
CREATE INDEX param_sets_status ON param_sets(status, id);
CREATE TABLE runs (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  created_utc TEXT NOT NULL,
  kind TEXT NOT NULL CHECK (kind IN ('bench','eval','sweep')),
  preset TEXT,
  detector TEXT,
  seed INTEGER,
  scenes INTEGER,
  images INTEGER,
  params_id INTEGER REFERENCES param_sets(id),
  run_dir TEXT,
  git TEXT,
  note TEXT,
  scores_json TEXT NOT NULL,
  bench_json TEXT
);
CREATE INDEX runs_detector ON runs(detector);
CREATE INDEX runs_preset ON runs(preset);
CREATE TABLE scores (
  run_id INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  key TEXT NOT NULL,
  value REAL,
  PRIMARY KEY (run_id, key)
);
CREATE INDEX scores_key ON scores(key, value);
CREATE TABLE image_results (
  run_id INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  scene_id INTEGER NOT NULL,
  im_id INTEGER NOT NULL,
  time_s REAL,
  n_estimates INTEGER NOT NULL,
  max_score REAL,
  mean_score REAL,
  PRIMARY KEY (run_id, scene_id, im_id)
);
)sql",
    // 1 -> 2: studies; param_sets gain study and objective (UNIQUE(study, detector,
    // hash)); runs accept kinds optimize and experiment. SQLite cannot change a UNIQUE
    // or CHECK constraint in place: both tables are rebuilt (create new, copy, drop old,
    // rename new: references from other tables stay valid). Open() runs this with
    // foreign keys off, so dropping the old tables cascades nothing.
    R"sql(
CREATE TABLE studies (
  name TEXT PRIMARY KEY,
  detector TEXT NOT NULL,
  validation_json TEXT NOT NULL,
  objective TEXT NOT NULL,
  goal TEXT NOT NULL DEFAULT 'max' CHECK (goal IN ('max','min')),
  dataset_dir TEXT NOT NULL,
  dir TEXT,
  created_utc TEXT NOT NULL
);
CREATE TABLE param_sets_v2 (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  study TEXT NOT NULL DEFAULT '',
  detector TEXT NOT NULL,
  params_json TEXT NOT NULL,
  hash TEXT NOT NULL,
  status TEXT NOT NULL DEFAULT 'queued' CHECK (status IN ('queued','running','done','invalid')),
  note TEXT,
  run_id INTEGER,
  objective REAL,
  created_utc TEXT NOT NULL,
  updated_utc TEXT NOT NULL,
  UNIQUE (study, detector, hash)
);
INSERT INTO param_sets_v2 (id, study, detector, params_json, hash, status, note, run_id, objective,
                           created_utc, updated_utc)
  SELECT id, '', detector, params_json, hash, status, note, run_id, NULL, created_utc, updated_utc
  FROM param_sets;
DROP TABLE param_sets;
ALTER TABLE param_sets_v2 RENAME TO param_sets;
CREATE INDEX param_sets_status ON param_sets(status, id);
CREATE INDEX param_sets_study ON param_sets(study, status, id);
CREATE TABLE runs_v2 (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  created_utc TEXT NOT NULL,
  kind TEXT NOT NULL CHECK (kind IN ('bench','eval','sweep','optimize','experiment')),
  preset TEXT,
  detector TEXT,
  seed INTEGER,
  scenes INTEGER,
  images INTEGER,
  params_id INTEGER REFERENCES param_sets(id),
  run_dir TEXT,
  git TEXT,
  note TEXT,
  scores_json TEXT NOT NULL,
  bench_json TEXT
);
INSERT INTO runs_v2 (id, created_utc, kind, preset, detector, seed, scenes, images, params_id, run_dir, git,
                     note, scores_json, bench_json)
  SELECT id, created_utc, kind, preset, detector, seed, scenes, images, params_id, run_dir, git, note,
         scores_json, bench_json
  FROM runs;
DROP TABLE runs;
ALTER TABLE runs_v2 RENAME TO runs;
CREATE INDEX runs_detector ON runs(detector);
CREATE INDEX runs_preset ON runs(preset);
CREATE INDEX runs_params ON runs(params_id);
)sql",
    // 2 -> 3: leases. A claimed set is running until lease_until (seconds since 1970, the
    // database's clock); its worker renews the lease while it runs; a set whose lease
    // ran out (its worker died) is claimed again. worker names the claim, attempts counts
    // the claims. Sets left running by an older testbed (no lease) are claimable.
    R"sql(
ALTER TABLE param_sets ADD COLUMN lease_until REAL;
ALTER TABLE param_sets ADD COLUMN worker TEXT;
ALTER TABLE param_sets ADD COLUMN attempts INTEGER NOT NULL DEFAULT 0;
)sql",
};
constexpr int kNumMigrations = sizeof(kMigrations) / sizeof(kMigrations[0]);
static_assert(kNumMigrations == kExperimentDbSchemaVersion, "one migration per schema version");

// Numbers of a SCORES.json, flattened with dotted keys. Booleans count as 0 / 1; strings,
// nulls and arrays (curves) are left out.
void Flatten(const json& j, const std::string& prefix, std::map<std::string, double>* out) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      Flatten(it.value(), prefix.empty() ? it.key() : prefix + "." + it.key(), out);
    }
  } else if (j.is_number()) {
    const double v = j.get<double>();
    if (std::isfinite(v)) (*out)[prefix] = v;
  } else if (j.is_boolean()) {
    (*out)[prefix] = j.get<bool>() ? 1.0 : 0.0;
  }
}

ParamSet ReadParamSet(const Stmt& s) {
  // Column order of kParamColumns.
  ParamSet p;
  p.id = s.Int(0);
  p.detector = s.Text(1);
  p.params_json = s.Text(2);
  p.hash = s.Text(3);
  p.status = ParseParamStatus(s.Text(4));
  p.note = s.Text(5);
  p.run_id = s.OptInt(6);
  p.created_utc = s.Text(7);
  p.updated_utc = s.Text(8);
  p.study = s.Text(9);
  if (!s.IsNull(10)) p.objective = s.Double(10);
  p.worker = s.Text(11);
  p.attempts = static_cast<int>(s.Int(12));
  p.lease_until_s = s.OptDouble(13);
  return p;
}
const char* const kParamColumns =
    "id, detector, params_json, hash, status, note, run_id, created_utc, updated_utc, study, objective, "
    "worker, attempts, lease_until";

const char* const kStudyColumns = "name, detector, validation_json, objective, goal, dataset_dir, dir, created_utc";

const char* const kRunColumns =
    "r.id, r.created_utc, r.kind, r.preset, r.detector, r.seed, r.scenes, r.images, r.params_id, "
    "p.params_json, r.run_dir, r.git, r.note, r.scores_json, r.bench_json, p.study";

RunRow ReadRun(const Stmt& s) {
  RunRow r;
  r.id = s.Int(0);
  r.created_utc = s.Text(1);
  r.kind = ParseRunKind(s.Text(2));
  r.preset = s.Text(3);
  r.detector = s.Text(4);
  r.seed = s.OptInt(5);
  if (!s.IsNull(6)) r.scenes = static_cast<int>(s.Int(6));
  if (!s.IsNull(7)) r.images = static_cast<int>(s.Int(7));
  r.params_id = s.OptInt(8);
  r.params_json = s.Text(9);
  r.run_dir = s.Text(10);
  r.git = s.Text(11);
  r.note = s.Text(12);
  r.scores_json = s.Text(13);
  r.bench_json = s.Text(14);
  r.study = s.Text(15);
  return r;
}

}  // namespace

// ------------------------------------------------------------------------ public helpers

namespace {

// Names of an enum's values, in declaration order.
template <typename E>
using NameTable = std::vector<std::pair<E, const char*>>;

const NameTable<RunKind>& RunKindNames() {
  static const NameTable<RunKind> t = {{RunKind::kBench, "bench"},
                                       {RunKind::kEval, "eval"},
                                       {RunKind::kSweep, "sweep"},
                                       {RunKind::kOptimize, "optimize"},
                                       {RunKind::kExperiment, "experiment"}};
  return t;
}

const NameTable<ParamStatus>& ParamStatusNames() {
  static const NameTable<ParamStatus> t = {{ParamStatus::kQueued, "queued"},
                                           {ParamStatus::kRunning, "running"},
                                           {ParamStatus::kDone, "done"},
                                           {ParamStatus::kInvalid, "invalid"}};
  return t;
}

// The name of v (the first name when v is not in the table).
template <typename E>
const char* NameOf(const NameTable<E>& t, E v) {
  for (const auto& [e, n] : t)
    if (e == v) return n;
  return t.front().second;
}

// The value named `name`; std::invalid_argument "WHAT 'NAME' is not one of a, b, c".
template <typename E>
E ValueNamed(const NameTable<E>& t, const std::string& name, const std::string& what) {
  std::string all;
  for (const auto& [e, n] : t) {
    if (name == n) return e;
    all += (all.empty() ? "" : ", ") + std::string(n);
  }
  throw std::invalid_argument(what + " '" + name + "' is not one of " + all);
}

}  // namespace

const char* RunKindName(RunKind kind) { return NameOf(RunKindNames(), kind); }
RunKind ParseRunKind(const std::string& name) { return ValueNamed(RunKindNames(), name, "run kind"); }
const char* ParamStatusName(ParamStatus status) { return NameOf(ParamStatusNames(), status); }
ParamStatus ParseParamStatus(const std::string& name) {
  return ValueNamed(ParamStatusNames(), name, "parameter-set status");
}

std::string CanonicalJson(const std::string& json_text, const std::string& what) {
  try {
    return json::parse(json_text).dump();  // nlohmann objects keep keys sorted
  } catch (const json::exception& e) {
    throw std::invalid_argument(what + ": not valid JSON: " + e.what());
  }
}

std::filesystem::path DefaultExperimentDbPath() {
  const char* env = std::getenv("TESTBED_DB");
  if (env && *env) return env;
  return "experiments.sqlite";
}

// ------------------------------------------------------------------------ ExperimentDb

struct ExperimentDb::Impl {
  std::filesystem::path path;
  std::string name;  // path (a URL without its password), for messages
  std::unique_ptr<db_sql::Connection> conn;
  int schema_version = 0;

  void Exec(const std::string& sql) { conn->Exec(sql); }
  Stmt Prepare(const std::string& sql) { return Stmt(conn->Prepare(sql)); }
  std::int64_t Changes() const { return conn->Changes(); }
  std::string Now() const { return conn->NowEpochSql(); }

  // BEGIN (SQLite: IMMEDIATE) ... COMMIT, rolled back on an exception.
  template <typename F>
  auto Transaction(F&& f) -> decltype(f()) {
    conn->Begin();
    try {
      if constexpr (std::is_void_v<decltype(f())>) {
        f();
        Exec("COMMIT");
      } else {
        auto r = f();
        Exec("COMMIT");
        return r;
      }
    } catch (...) {
      conn->Rollback();
      throw;
    }
  }

  // Id of the (study, detector, params) row, inserting with `status` when new.
  std::int64_t ParamSetId(const std::string& detector, const std::string& params_json,
                          ParamStatus status_if_new, const std::string& study = "",
                          bool* inserted = nullptr) {
    const std::string canonical = CanonicalJson(params_json, name + ": params of detector '" + detector + "'");
    if (!json::parse(canonical).is_object()) {
      throw ExperimentDbError(name + ": params of detector '" + detector + "' must be a JSON object");
    }
    const std::string hash = Sha1Hex(canonical);
    {
      // Present already: no insert attempt (which would use up an AUTOINCREMENT id).
      Stmt s = Prepare("SELECT id FROM param_sets WHERE study = ? AND detector = ? AND hash = ?");
      s.Bind(1, study).Bind(2, detector).Bind(3, hash);
      if (s.Step()) {
        if (inserted) *inserted = false;
        return s.Int(0);
      }
    }
    const std::string now = UtcNow();
    Prepare("INSERT INTO param_sets (detector, params_json, hash, status, created_utc, "
            "updated_utc, study) VALUES (?, ?, ?, ?, ?, ?, ?) ON CONFLICT DO NOTHING")
        .Bind(1, detector)
        .Bind(2, canonical)
        .Bind(3, hash)
        .Bind(4, std::string(ParamStatusName(status_if_new)))
        .Bind(5, now)
        .Bind(6, now)
        .Bind(7, study)
        .Run();
    if (inserted) *inserted = Changes() > 0;
    Stmt s = Prepare("SELECT id FROM param_sets WHERE study = ? AND detector = ? AND hash = ?");
    s.Bind(1, study).Bind(2, detector).Bind(3, hash);
    if (!s.Step()) throw ExperimentDbError(name + ": parameter set vanished after insert");
    return s.Int(0);
  }

  // The set's status (its lease given up); `claim` non-empty: only while that claim
  // holds it (false when it does not, nothing written).
  bool SetStatus(std::int64_t id, ParamStatus status, const std::string* note, std::optional<std::int64_t> run_id,
                 std::optional<double> objective = std::nullopt, const std::string& claim = "") {
    Stmt s = Prepare(std::string("UPDATE param_sets SET status = ?, note = COALESCE(?, note), "
                                 "run_id = COALESCE(?, run_id), updated_utc = ?, objective = COALESCE(?, objective), "
                                 "lease_until = NULL WHERE id = ?") +
                     (claim.empty() ? "" : " AND status = 'running' AND worker = ?"));
    s.Bind(1, std::string(ParamStatusName(status)));
    if (note) {
      s.Bind(2, *note);
    } else {
      s.BindNull(2);
    }
    s.Bind(3, run_id).Bind(4, UtcNow());
    if (objective && std::isfinite(*objective)) {
      s.Bind(5, *objective);
    } else {
      s.BindNull(5);
    }
    s.Bind(6, id);
    if (!claim.empty()) s.Bind(7, claim);
    s.Run();
    if (Changes() > 0) return true;
    if (claim.empty()) throw ExperimentDbError(name + ": parameter set " + std::to_string(id) + " does not exist");
    return false;
  }

  // The run, its scores and image rows (inside the caller's transaction); its id.
  std::int64_t InsertRun(const RunRecord& run, const json& scores);
};

ExperimentDb::ExperimentDb(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ExperimentDb::ExperimentDb(ExperimentDb&&) noexcept = default;
ExperimentDb& ExperimentDb::operator=(ExperimentDb&&) noexcept = default;
ExperimentDb::~ExperimentDb() = default;

const std::filesystem::path& ExperimentDb::Path() const { return impl_->path; }
int ExperimentDb::SchemaVersion() const { return impl_->schema_version; }

namespace {

// The URL without its password ("postgresql://u:secret@h/db" -> "postgresql://u:***@h/db").
std::string RedactedUrl(const std::string& url) {
  const auto scheme = url.find("://");
  const auto at = url.find('@', scheme == std::string::npos ? 0 : scheme + 3);
  if (scheme == std::string::npos || at == std::string::npos) return url;
  const auto colon = url.find(':', scheme + 3);
  if (colon == std::string::npos || colon > at) return url;
  return url.substr(0, colon + 1) + "***" + url.substr(at);
}

// The SQLite file: checked, opened, migrated.
std::unique_ptr<db_sql::Connection> OpenSqlite(const std::filesystem::path& path, const std::string& name,
                                               const ExperimentDbOptions& options) {
  const bool exists = std::filesystem::exists(path);
  if (!exists && !options.create) {
    throw ExperimentDbError(name + ": no such experiment database (pass --db, or set TESTBED_DB)");
  }
  if (exists && std::filesystem::is_directory(path)) {
    throw ExperimentDbError(name + ": is a directory, not an experiment database");
  }
  if (exists && !options.create && std::filesystem::file_size(path) == 0) {
    throw ExperimentDbError(name + ": an empty file, not an experiment database");
  }
  if (exists && ::access(name.c_str(), W_OK) != 0) {
    throw ExperimentDbError(name + ": read-only (the experiment database must be writable: "
                            "chmod u+w, or pass another --db)");
  }
  if (!exists && path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  const int flags = SQLITE_OPEN_READWRITE | (options.create ? SQLITE_OPEN_CREATE : 0) | SQLITE_OPEN_NOMUTEX;
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(name.c_str(), &db, flags, nullptr) != SQLITE_OK) {
    const std::string msg = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close_v2(db);
    throw ExperimentDbError(name + ": cannot open: " + msg);
  }
  auto conn = std::make_unique<SqliteConnection>(db, name);
  sqlite3_busy_timeout(db, options.busy_timeout_ms);
  try {
    // journal_mode=WAL needs a lock itself; the busy handler covers it.
    conn->Exec("PRAGMA journal_mode=WAL");
    // Foreign keys stay off through the migrations (version 2 rebuilds tables: dropping
    // the old runs table must not cascade to scores); on afterwards.
    conn->Exec("PRAGMA foreign_keys=OFF");
    conn->Exec("PRAGMA synchronous=NORMAL");
  } catch (const ExperimentDbError& e) {
    throw ExperimentDbError(std::string(e.what()) + " (not an SQLite database?)");
  }
  conn->Begin();
  try {
    conn->Exec("CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL)");
    int version = 0;
    {
      Stmt s(conn->Prepare("SELECT MAX(version) FROM schema_version"));
      if (s.Step() && !s.IsNull(0)) version = static_cast<int>(s.Int(0));
    }
    if (version > kExperimentDbSchemaVersion) {
      throw ExperimentDbError(name + ": schema version " + std::to_string(version) + " is newer than this build's " +
                              std::to_string(kExperimentDbSchemaVersion) + " (update the testbed)");
    }
    for (int v = version; v < kExperimentDbSchemaVersion; ++v) {
      conn->Exec(kMigrations[v]);
      Stmt(conn->Prepare("INSERT INTO schema_version (version) VALUES (?)")).Bind(1, v + 1).Run();
    }
    conn->Exec("COMMIT");
  } catch (...) {
    conn->Rollback();
    throw;
  }
  conn->Exec("PRAGMA foreign_keys=ON");
  return conn;
}

}  // namespace

bool IsExperimentDbUrl(const std::string& location) {
  return location.rfind("postgresql://", 0) == 0 || location.rfind("postgres://", 0) == 0;
}

bool ExperimentDbHasPostgres() { return db_sql::PostgresAvailable(); }

ExperimentDb ExperimentDb::Open(const std::filesystem::path& path, const ExperimentDbOptions& options) {
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  const std::string location = path.string();
  if (IsExperimentDbUrl(location)) {
    impl->name = RedactedUrl(location);
    impl->conn = db_sql::OpenPostgres(location, impl->name, options.create);
  } else {
    impl->name = location;
    impl->conn = OpenSqlite(path, impl->name, options);
  }
  impl->schema_version = kExperimentDbSchemaVersion;
  return ExperimentDb(std::move(impl));
}

namespace {

// The run's scores_json parsed (an object), or ExperimentDbError.
json RunScores(const RunRecord& run, const std::string& db_name) {
  json scores;
  try {
    scores = json::parse(run.scores_json);
  } catch (const json::exception& e) {
    throw ExperimentDbError(db_name + ": scores of the run are not valid JSON: " + e.what());
  }
  if (!scores.is_object()) throw ExperimentDbError(db_name + ": scores of the run must be a JSON object");
  return scores;
}

}  // namespace

std::int64_t ExperimentDb::Impl::InsertRun(const RunRecord& run, const json& scores) {
  std::map<std::string, double> flat;
  Flatten(scores, "", &flat);
  std::optional<std::int64_t> params_id = run.params_id;
  if (params_id) {
    Stmt s = Prepare("SELECT id FROM param_sets WHERE id = ?");
    s.Bind(1, *params_id);
    if (!s.Step()) {
      throw ExperimentDbError(name + ": parameter set " + std::to_string(*params_id) + " does not exist");
    }
  } else if (!run.params_json.empty()) {
    params_id = ParamSetId(run.detector, run.params_json, ParamStatus::kDone);
  }
  Stmt ins = Prepare(
      "INSERT INTO runs (created_utc, kind, preset, detector, seed, scenes, images, params_id, "
      "run_dir, git, note, scores_json, bench_json) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?) RETURNING id");
  ins.Bind(1, run.created_utc.empty() ? UtcNow() : run.created_utc)
      .Bind(2, std::string(RunKindName(run.kind)))
      .BindText(3, run.preset)
      .BindText(4, run.detector)
      .Bind(5, run.seed)
      .Bind(6, run.scenes)
      .Bind(7, run.images)
      .Bind(8, params_id)
      .BindText(9, run.run_dir)
      .BindText(10, run.git)
      .BindText(11, run.note)
      .Bind(12, scores.dump())
      .BindText(13, run.bench_json);
  if (!ins.Step()) throw ExperimentDbError(name + ": the run's insert returned no id");
  const std::int64_t id = ins.Int(0);
  ins.Run();
  {
    Stmt s = Prepare("INSERT INTO scores (run_id, key, value) VALUES (?, ?, ?)");
    for (const auto& [key, value] : flat) {
      s.Bind(1, id).Bind(2, key).Bind(3, value).Run();
    }
  }
  Stmt s = Prepare(
      "INSERT INTO image_results (run_id, scene_id, im_id, time_s, n_estimates, max_score, mean_score) "
      "VALUES (?,?,?,?,?,?,?) ON CONFLICT (run_id, scene_id, im_id) DO UPDATE SET time_s = excluded.time_s, "
      "n_estimates = excluded.n_estimates, max_score = excluded.max_score, mean_score = excluded.mean_score");
  for (const ImageResultRow& r : run.images_results) {
    s.Bind(1, id).Bind(2, r.scene_id).Bind(3, r.im_id);
    if (r.time_s >= 0) {
      s.Bind(4, r.time_s);
    } else {
      s.BindNull(4);
    }
    s.Bind(5, r.n_estimates).Bind(6, r.max_score).Bind(7, r.mean_score).Run();
  }
  return id;
}

std::int64_t ExperimentDb::AddRun(const RunRecord& run) {
  const json scores = RunScores(run, impl_->name);
  return impl_->Transaction([&] { return impl_->InsertRun(run, scores); });
}

std::optional<std::int64_t> ExperimentDb::FinishClaim(const ParamSet& claim, const RunRecord& run,
                                                      std::optional<double> objective) {
  const json scores = RunScores(run, impl_->name);
  if (claim.worker.empty()) throw ExperimentDbError(impl_->name + ": FinishClaim needs a set from ClaimNext");
  return impl_->Transaction([&]() -> std::optional<std::int64_t> {
    Stmt held = impl_->Prepare(std::string("SELECT id FROM param_sets WHERE id = ? AND status = 'running' AND "
                                           "worker = ?") +
                               impl_->conn->ForUpdateSql(false));
    held.Bind(1, claim.id).Bind(2, claim.worker);
    if (!held.Step()) return std::nullopt;  // the lease ran out and another worker took it, or it is done
    held.Reset();
    RunRecord linked = run;
    linked.params_id = claim.id;
    const std::int64_t run_id = impl_->InsertRun(linked, scores);
    impl_->SetStatus(claim.id, ParamStatus::kDone, nullptr, run_id, objective, claim.worker);
    return run_id;
  });
}

std::vector<RunRow> ExperimentDb::ListRuns(const RunFilter& filter) const {
  std::string sql = std::string("SELECT ") + kRunColumns +
                    " FROM runs r LEFT JOIN param_sets p ON p.id = r.params_id WHERE 1 = 1";
  std::vector<std::string> args;
  if (!filter.detector.empty()) sql += " AND r.detector = ?", args.push_back(filter.detector);
  if (!filter.preset.empty()) sql += " AND r.preset = ?", args.push_back(filter.preset);
  if (filter.kind) sql += " AND r.kind = ?", args.push_back(RunKindName(*filter.kind));
  sql += " ORDER BY r.id DESC";
  if (filter.limit > 0) sql += " LIMIT " + std::to_string(filter.limit);
  Stmt s = impl_->Prepare(sql);
  for (std::size_t i = 0; i < args.size(); ++i) s.Bind(static_cast<int>(i + 1), args[i]);
  std::vector<RunRow> out;
  while (s.Step()) out.push_back(ReadRun(s));
  std::reverse(out.begin(), out.end());
  Stmt sc = impl_->Prepare("SELECT key, value FROM scores WHERE run_id = ?");
  for (RunRow& r : out) {
    sc.Bind(1, r.id);
    while (sc.Step()) r.scores[sc.Text(0)] = sc.Double(1);
    sc.Reset();
  }
  return out;
}

std::optional<RunRow> ExperimentDb::FindRun(std::int64_t id) const {
  Stmt s = impl_->Prepare(std::string("SELECT ") + kRunColumns +
                          " FROM runs r LEFT JOIN param_sets p ON p.id = r.params_id WHERE r.id = ?");
  s.Bind(1, id);
  if (!s.Step()) return std::nullopt;
  RunRow r = ReadRun(s);
  Stmt sc = impl_->Prepare("SELECT key, value FROM scores WHERE run_id = ?");
  sc.Bind(1, id);
  while (sc.Step()) r.scores[sc.Text(0)] = sc.Double(1);
  return r;
}

RunRow ExperimentDb::GetRun(std::int64_t id) const {
  std::optional<RunRow> r = FindRun(id);
  if (!r) throw ExperimentDbError("run " + std::to_string(id) + " is not in " + impl_->name);
  return *r;
}

std::vector<ImageResultRow> ExperimentDb::ImageResults(std::int64_t run_id) const {
  Stmt s = impl_->Prepare(
      "SELECT scene_id, im_id, time_s, n_estimates, max_score, mean_score FROM image_results "
      "WHERE run_id = ? ORDER BY scene_id, im_id");
  s.Bind(1, run_id);
  std::vector<ImageResultRow> out;
  while (s.Step()) {
    ImageResultRow r;
    r.scene_id = static_cast<int>(s.Int(0));
    r.im_id = static_cast<int>(s.Int(1));
    r.time_s = s.IsNull(2) ? -1 : s.Double(2);
    r.n_estimates = static_cast<int>(s.Int(3));
    r.max_score = s.Double(4);
    r.mean_score = s.Double(5);
    out.push_back(r);
  }
  return out;
}

std::int64_t ExperimentDb::Enqueue(const std::string& detector, const std::string& params_json,
                                   const std::string& study, bool* inserted) {
  if (detector.empty()) throw ExperimentDbError(impl_->name + ": Enqueue needs a detector name");
  return impl_->Transaction([&] {
    if (!study.empty()) {
      Stmt s = impl_->Prepare("SELECT detector FROM studies WHERE name = ?");
      s.Bind(1, study);
      if (!s.Step()) throw ExperimentDbError(impl_->name + ": study '" + study + "' does not exist");
      if (s.Text(0) != detector) {
        throw ExperimentDbError(impl_->name + ": study '" + study + "' is of detector '" + s.Text(0) + "', not '" +
                                detector + "'");
      }
    }
    return impl_->ParamSetId(detector, params_json, ParamStatus::kQueued, study, inserted);
  });
}

namespace {

// "host/pid/N/nonce": one claim of this process, unique across machines.
std::string NewClaimName() {
  static std::atomic<long long> counter{0};
  static const std::string process = [] {
    char host[256] = "host";
    gethostname(host, sizeof(host) - 1);
    host[sizeof(host) - 1] = 0;
    std::random_device rd;
    char nonce[24];
    std::snprintf(nonce, sizeof(nonce), "%08x", rd());
    return std::string(host) + "/" + std::to_string(getpid()) + "/" + nonce;
  }();
  return process + "/" + std::to_string(++counter);
}

}  // namespace

std::optional<ParamSet> ExperimentDb::ClaimNext(const std::string& detector, const std::string& study) {
  return ClaimNext(detector, study, ClaimOptions{});
}

std::optional<ParamSet> ExperimentDb::ClaimNext(const std::string& detector, const std::string& study,
                                                const ClaimOptions& options) {
  if (!(options.lease_s > 0)) throw ExperimentDbError(impl_->name + ": ClaimNext: lease_s must be > 0");
  const std::string now = impl_->Now();
  // Queued sets, and running ones whose lease ran out (their worker died): the oldest,
  // skipping rows another transaction is claiming (PostgreSQL; SQLite's write lock
  // serialises claimers), set running under a fresh lease in the same statement.
  std::string pick = "SELECT id FROM param_sets WHERE (status = 'queued' OR (status = 'running' AND "
                     "(lease_until IS NULL OR lease_until < " + now + ")))";
  std::vector<std::string> args;
  if (!detector.empty()) pick += " AND detector = ?", args.push_back(detector);
  if (!study.empty()) pick += " AND study = ?", args.push_back(study);
  pick += std::string(" ORDER BY id LIMIT 1") + impl_->conn->ForUpdateSql(true);
  const std::string sql = "UPDATE param_sets SET status = 'running', worker = ?, attempts = attempts + 1, "
                          "lease_until = " + now + " + ?, updated_utc = ? WHERE id = (" + pick + ") RETURNING " +
                          kParamColumns;
  const std::string claim = options.worker.empty() ? NewClaimName() : options.worker + "/" + NewClaimName();
  return impl_->Transaction([&]() -> std::optional<ParamSet> {
    Stmt s = impl_->Prepare(sql);
    s.Bind(1, claim).Bind(2, options.lease_s).Bind(3, UtcNow());
    for (std::size_t i = 0; i < args.size(); ++i) s.Bind(static_cast<int>(i + 4), args[i]);
    if (!s.Step()) return std::nullopt;
    ParamSet p = ReadParamSet(s);
    s.Run();
    return p;
  });
}

bool ExperimentDb::RenewLease(const ParamSet& claim, double lease_s) {
  return impl_->Transaction([&] {
    impl_->Prepare("UPDATE param_sets SET lease_until = " + impl_->Now() +
                   " + ? WHERE id = ? AND status = 'running' AND worker = ?")
        .Bind(1, lease_s)
        .Bind(2, claim.id)
        .Bind(3, claim.worker)
        .Run();
    return impl_->Changes() > 0;
  });
}

std::optional<double> ExperimentDb::SecondsToLeaseEnd(const std::string& detector, const std::string& study) const {
  std::string sql = "SELECT COUNT(*), MIN(COALESCE(lease_until, 0)) - " + impl_->Now() +
                    " FROM param_sets WHERE status = 'running'";
  std::vector<std::string> args;
  if (!detector.empty()) sql += " AND detector = ?", args.push_back(detector);
  if (!study.empty()) sql += " AND study = ?", args.push_back(study);
  Stmt s = impl_->Prepare(sql);
  for (std::size_t i = 0; i < args.size(); ++i) s.Bind(static_cast<int>(i + 1), args[i]);
  if (!s.Step() || s.Int(0) == 0) return std::nullopt;
  return s.Double(1);
}

void ExperimentDb::MarkDone(std::int64_t param_id, std::optional<std::int64_t> run_id,
                            std::optional<double> objective) {
  impl_->Transaction([&] { impl_->SetStatus(param_id, ParamStatus::kDone, nullptr, run_id, objective); });
}

void ExperimentDb::Requeue(std::int64_t param_id) {
  impl_->Transaction([&] { impl_->SetStatus(param_id, ParamStatus::kQueued, nullptr, std::nullopt); });
}

void ExperimentDb::MarkInvalid(std::int64_t param_id, const std::string& reason) {
  impl_->Transaction([&] { impl_->SetStatus(param_id, ParamStatus::kInvalid, &reason, std::nullopt); });
}

ParamSet ExperimentDb::GetParamSet(std::int64_t param_id) const {
  Stmt s = impl_->Prepare(std::string("SELECT ") + kParamColumns + " FROM param_sets WHERE id = ?");
  s.Bind(1, param_id);
  if (!s.Step()) {
    throw ExperimentDbError("parameter set " + std::to_string(param_id) + " is not in " + impl_->name);
  }
  return ReadParamSet(s);
}

std::vector<ParamSet> ExperimentDb::ListParamSets(const std::string& detector,
                                                  std::optional<ParamStatus> status) const {
  ParamSetFilter f;
  f.detector = detector;
  f.status = status;
  return ListParamSets(f);
}

std::vector<ParamSet> ExperimentDb::ListParamSets(const ParamSetFilter& filter) const {
  std::string sql = std::string("SELECT ") + kParamColumns + " FROM param_sets WHERE 1 = 1";
  std::vector<std::string> args;
  if (!filter.detector.empty()) sql += " AND detector = ?", args.push_back(filter.detector);
  if (filter.status) sql += " AND status = ?", args.push_back(ParamStatusName(*filter.status));
  if (!filter.study.empty()) sql += " AND study = ?", args.push_back(filter.study);
  sql += " ORDER BY id";
  Stmt s = impl_->Prepare(sql);
  for (std::size_t i = 0; i < args.size(); ++i) s.Bind(static_cast<int>(i + 1), args[i]);
  std::vector<ParamSet> out;
  while (s.Step()) out.push_back(ReadParamSet(s));
  return out;
}

std::vector<ParamSet> ExperimentDb::RankedParamSets(const std::string& study_name) const {
  const Study study = GetStudy(study_name);
  ParamSetFilter f;
  f.study = study_name;
  std::vector<ParamSet> sets = ListParamSets(f);
  auto group = [](const ParamSet& p) {
    switch (p.status) {
      case ParamStatus::kDone: return p.objective ? 0 : 1;
      case ParamStatus::kRunning: return 2;
      case ParamStatus::kQueued: return 3;
      case ParamStatus::kInvalid: return 4;
    }
    return 5;
  };
  std::stable_sort(sets.begin(), sets.end(), [&](const ParamSet& a, const ParamSet& b) {
    const int ga = group(a), gb = group(b);
    if (ga != gb) return ga < gb;
    if (ga == 0 && *a.objective != *b.objective) {
      return study.minimize ? *a.objective < *b.objective : *a.objective > *b.objective;
    }
    return a.id < b.id;
  });
  return sets;
}

std::optional<ParamSet> ExperimentDb::BestParamSet(const std::string& study) const {
  const std::vector<ParamSet> ranked = RankedParamSets(study);
  if (ranked.empty() || ranked[0].status != ParamStatus::kDone || !ranked[0].objective) return std::nullopt;
  return ranked[0];
}

// ------------------------------------------------------------------------ studies

std::string Study::ValidationJson() const {
  json j = {{"preset", preset}, {"scenes", scenes}, {"seed", seed},
            {"sensor", sensor.empty() ? json(nullptr) : json(sensor)}};
  return j.dump();
}

namespace {

Study ReadStudy(const Stmt& s, const std::string& db_name) {
  // Column order of kStudyColumns.
  Study st;
  st.name = s.Text(0);
  st.detector = s.Text(1);
  const std::string v = s.Text(2);
  try {
    const json j = json::parse(v);
    st.preset = j.value("preset", "");
    st.scenes = j.value("scenes", 0);
    st.seed = j.value("seed", std::int64_t{0});
    if (j.contains("sensor") && j["sensor"].is_string()) st.sensor = j["sensor"].get<std::string>();
  } catch (const json::exception& e) {
    throw ExperimentDbError(db_name + ": study '" + st.name + "': validation_json is malformed: " + e.what());
  }
  st.objective = s.Text(3);
  st.minimize = s.Text(4) == "min";
  st.dataset_dir = s.Text(5);
  st.dir = s.Text(6);
  st.created_utc = s.Text(7);
  return st;
}

bool ValidStudyName(const std::string& n) {
  if (n.empty() || n.size() > 200) return false;
  for (char c : n) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) return false;
  }
  return true;
}

}  // namespace

Study ExperimentDb::CreateStudy(const Study& study) {
  if (!ValidStudyName(study.name)) {
    throw ExperimentDbError(impl_->name + ": study name '" + study.name +
                            "': use letters, digits, '_', '-', '.' (1-200 characters)");
  }
  if (study.detector.empty()) throw ExperimentDbError(impl_->name + ": study '" + study.name + "' needs a detector");
  if (study.objective.empty()) throw ExperimentDbError(impl_->name + ": study '" + study.name + "' needs an objective");
  return impl_->Transaction([&] {
    {
      Stmt s = impl_->Prepare(std::string("SELECT ") + kStudyColumns + " FROM studies WHERE name = ?");
      s.Bind(1, study.name);
      if (s.Step()) {
        const Study old = ReadStudy(s, impl_->name);
        std::string diff;
        auto cmp = [&](const char* what, const std::string& a, const std::string& b) {
          if (a != b) diff += std::string(diff.empty() ? "" : ", ") + what + " '" + a + "' vs '" + b + "'";
        };
        cmp("detector", old.detector, study.detector);
        cmp("validation set", old.ValidationJson(), study.ValidationJson());
        cmp("objective", old.objective, study.objective);
        cmp("goal", old.minimize ? "min" : "max", study.minimize ? "min" : "max");
        if (!diff.empty()) {
          throw ExperimentDbError(impl_->name + ": study '" + study.name + "' exists with another spec (" + diff +
                                  "); pick another --study name");
        }
        return old;
      }
    }
    Study st = study;
    if (st.created_utc.empty()) st.created_utc = UtcNow();
    impl_->Prepare("INSERT INTO studies (name, detector, validation_json, objective, goal, dataset_dir, dir, "
                   "created_utc) VALUES (?,?,?,?,?,?,?,?)")
        .Bind(1, st.name)
        .Bind(2, st.detector)
        .Bind(3, st.ValidationJson())
        .Bind(4, st.objective)
        .Bind(5, std::string(st.minimize ? "min" : "max"))
        .Bind(6, st.dataset_dir)
        .BindText(7, st.dir)
        .Bind(8, st.created_utc)
        .Run();
    return st;
  });
}

std::optional<Study> ExperimentDb::FindStudy(const std::string& name) const {
  Stmt s = impl_->Prepare(std::string("SELECT ") + kStudyColumns + " FROM studies WHERE name = ?");
  s.Bind(1, name);
  if (!s.Step()) return std::nullopt;
  return ReadStudy(s, impl_->name);
}

Study ExperimentDb::GetStudy(const std::string& name) const {
  std::optional<Study> s = FindStudy(name);
  if (!s) {
    std::string names;
    for (const Study& st : ListStudies()) names += (names.empty() ? "" : ", ") + st.name;
    throw ExperimentDbError("study '" + name + "' is not in " + impl_->name +
                            (names.empty() ? std::string(" (it has no studies; testbed optimize init makes one)")
                                           : " (studies: " + names + ")"));
  }
  return *s;
}

std::vector<Study> ExperimentDb::ListStudies() const {
  Stmt s = impl_->Prepare(std::string("SELECT ") + kStudyColumns + " FROM studies ORDER BY name");
  std::vector<Study> out;
  while (s.Step()) out.push_back(ReadStudy(s, impl_->name));
  return out;
}

// ------------------------------------------------------------------------ RecordRun

namespace {

std::string ReadText(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw ExperimentDbError(file.string() + ": cannot read");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A run folder's JSON document (SCORES.json, bench.json) through the strict reader
// (core/json_reader.h): malformed text, a duplicate key or a top that is not an object is
// an ExperimentDbError "FILE:LINE:COL: malformed JSON: ..." / "FILE: /PATH: ...". Returned
// as a sorted-key json, so the stored scores_json / bench_json keep their bytes.
json ParseJsonFile(const std::filesystem::path& file) {
  const std::string text = ReadText(file);
  try {
    const Json strict = ParseJsonText(text, file.string());
    const JsonCursor root{&strict, file.string(), ""};
    if (!root.IsObject()) root.Fail("must be an object, got " + JsonTypeName(strict));
  } catch (const JsonError& e) {
    throw ExperimentDbError(e.what());
  }
  return json::parse(text);
}

std::string Shown(const json& v) {
  std::string s = v.dump();
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return s;
}

// "FILE: /FIELD: constraint, got VALUE", the strict reader's format; `field` is a JSON
// pointer below the root without its leading "/" ("seed", "time_per_image_s/1").
std::string FieldError(const std::filesystem::path& file, const std::string& field, const std::string& what,
                       const json& v) {
  return file.string() + ": /" + field + ": " + what + ", got " + Shown(v);
}

std::string OptString(const json& j, const std::filesystem::path& file, const std::string& field) {
  auto it = j.find(field);
  if (it == j.end() || it->is_null()) return "";
  if (!it->is_string()) throw ExperimentDbError(FieldError(file, field, "must be a string", *it));
  return it->get<std::string>();
}

std::optional<std::int64_t> OptInt(const json& j, const std::filesystem::path& file, const std::string& field) {
  auto it = j.find(field);
  if (it == j.end() || it->is_null()) return std::nullopt;
  if (it->is_number_integer()) return it->get<std::int64_t>();
  if (it->is_number_float()) {
    const double d = it->get<double>();
    if (std::floor(d) == d && std::abs(d) < 9e15) return static_cast<std::int64_t>(d);
  }
  throw ExperimentDbError(FieldError(file, field, "must be an integer", *it));
}

std::optional<int> OptCount(const json& j, const std::filesystem::path& file, const std::string& field) {
  std::optional<std::int64_t> v = OptInt(j, file, field);
  if (!v) return std::nullopt;
  if (*v < 0 || *v > 2000000000) {
    throw ExperimentDbError(FieldError(file, field, "must be a count >= 0", j.at(field)));
  }
  return static_cast<int>(*v);
}

}  // namespace

void AddEstimatesToImageResults(const std::vector<PoseEstimate>& estimates,
                                std::map<std::pair<int, int>, ImageResultRow>* rows) {
  std::map<std::pair<int, int>, double> score_sum;
  for (const PoseEstimate& e : estimates) {
    ImageResultRow& r = (*rows)[{e.scene_id, e.im_id}];
    r.scene_id = e.scene_id;
    r.im_id = e.im_id;
    if (r.n_estimates == 0 || e.score > r.max_score) r.max_score = e.score;
    ++r.n_estimates;
    score_sum[{e.scene_id, e.im_id}] += e.score;
    if (e.time_s >= 0) r.time_s = e.time_s;
  }
  for (auto& [key, r] : *rows) {
    if (r.n_estimates > 0) r.mean_score = score_sum[key] / r.n_estimates;
  }
}

namespace {

// bench.json's per-image times (a list of seconds; a single number is allowed and unused).
std::vector<double> BenchTimes(const json& bench, const std::filesystem::path& bench_file) {
  std::vector<double> bench_times;
  auto it = bench.find("time_per_image_s");
  if (it == bench.end() || it->is_null()) return bench_times;
  if (it->is_array()) {
    for (std::size_t i = 0; i < it->size(); ++i) {
      if (!(*it)[i].is_number()) {
        throw ExperimentDbError(FieldError(bench_file, "time_per_image_s/" + std::to_string(i),
                                           "must be a number (seconds)", (*it)[i]));
      }
      bench_times.push_back((*it)[i].get<double>());
    }
  } else if (!it->is_number()) {
    throw ExperimentDbError(FieldError(bench_file, "time_per_image_s", "must be a list of seconds", *it));
  }
  return bench_times;
}

// The run's fields from its bench.json; the dataset folder it names.
void ReadBenchJson(const std::filesystem::path& bench_file, const std::filesystem::path& run_dir, RunRecord* rec,
                   std::filesystem::path* dataset_dir, std::vector<double>* bench_times) {
  const json bench = ParseJsonFile(bench_file);
  rec->bench_json = bench.dump();
  rec->kind = RunKind::kBench;
  const std::string kind = OptString(bench, bench_file, "kind");
  if (!kind.empty()) {
    try {
      rec->kind = ParseRunKind(kind);
    } catch (const std::invalid_argument&) {
      throw ExperimentDbError(FieldError(bench_file, "kind", "must be bench, eval, sweep, optimize or experiment",
                                         bench.at("kind")));
    }
  }
  rec->preset = OptString(bench, bench_file, "preset");
  rec->detector = OptString(bench, bench_file, "detector");
  rec->seed = OptInt(bench, bench_file, "seed");
  rec->scenes = OptCount(bench, bench_file, "scenes");
  rec->images = OptCount(bench, bench_file, "images");
  rec->git = OptString(bench, bench_file, "git");
  rec->note = OptString(bench, bench_file, "note");
  // An optimiser's run names its parameter set (bench.json "optimize": {"param_set": ID}).
  if (auto it = bench.find("optimize"); it != bench.end() && it->is_object() && it->contains("param_set")) {
    rec->params_id = OptInt(*it, bench_file, "param_set");
  }
  if (auto it = bench.find("params"); it != bench.end() && !it->is_null()) {
    if (!it->is_object()) throw ExperimentDbError(FieldError(bench_file, "params", "must be an object", *it));
    rec->params_json = it->dump();
  }
  const std::string dataset = OptString(bench, bench_file, "dataset");
  if (!dataset.empty()) {
    const std::filesystem::path d(dataset);
    *dataset_dir = d.is_absolute() ? d : run_dir / d;
  }
  *bench_times = BenchTimes(bench, bench_file);
}

// One row per image of the dataset's test split (else its first split), no estimates yet.
std::map<std::pair<int, int>, ImageResultRow> DatasetImageRows(const std::filesystem::path& dataset_dir,
                                                               const std::filesystem::path& run_dir) {
  std::map<std::pair<int, int>, ImageResultRow> rows;
  try {
    BopReader reader(dataset_dir);
    std::vector<std::string> splits = reader.Splits();
    const std::string split =
        std::find(splits.begin(), splits.end(), "test") != splits.end() ? "test" : (splits.empty() ? "" : splits[0]);
    if (!split.empty()) {
      for (int scene_id : reader.Scenes(split)) {
        const BopScene s = reader.LoadScene(split, scene_id);
        for (const auto& kv : s.images) rows[{scene_id, kv.first}] = {scene_id, kv.first, -1, 0, 0, 0};
      }
    }
  } catch (const std::runtime_error& e) {
    throw ExperimentDbError(std::string("dataset of run ") + run_dir.string() + ": " + e.what());
  }
  return rows;
}

}  // namespace

std::int64_t RecordRun(const std::filesystem::path& db_path, const std::filesystem::path& run_dir) {
  if (!std::filesystem::is_directory(run_dir)) {
    throw ExperimentDbError(run_dir.string() + ": not a run folder (no such directory)");
  }
  const std::filesystem::path scores_file = run_dir / "SCORES.json";
  if (!std::filesystem::exists(scores_file)) {
    throw ExperimentDbError(scores_file.string() + ": missing (a run folder needs SCORES.json)");
  }
  const json scores = ParseJsonFile(scores_file);

  RunRecord rec;
  rec.kind = RunKind::kEval;
  rec.run_dir = std::filesystem::absolute(run_dir).lexically_normal().string();
  rec.scores_json = scores.dump();
  std::filesystem::path dataset_dir = run_dir / "dataset";
  std::vector<double> bench_times;
  const std::filesystem::path bench_file = run_dir / "bench.json";
  if (std::filesystem::exists(bench_file)) ReadBenchJson(bench_file, run_dir, &rec, &dataset_dir, &bench_times);
  if (!rec.images) rec.images = OptCount(scores, scores_file, "images");

  // Per-image rows: the dataset's images (when readable), then the results' estimates.
  std::map<std::pair<int, int>, ImageResultRow> rows;
  if (std::filesystem::is_directory(dataset_dir)) {
    rows = DatasetImageRows(dataset_dir, run_dir);
    if (!rec.scenes) {
      std::set<int> scene_ids;
      for (const auto& kv : rows) scene_ids.insert(kv.first.first);
      if (!scene_ids.empty()) rec.scenes = static_cast<int>(scene_ids.size());
    }
  }
  const std::filesystem::path results_file = run_dir / "results.csv";
  if (std::filesystem::exists(results_file)) {
    std::vector<PoseEstimate> ests;
    try {
      ests = ReadPoseResults(results_file);
    } catch (const std::exception& e) {
      throw ExperimentDbError(e.what());
    }
    AddEstimatesToImageResults(ests, &rows);
  }
  // bench.json's list is in image order ((scene, im) ascending) when its length matches.
  if (!bench_times.empty() && bench_times.size() == rows.size()) {
    std::size_t i = 0;
    for (auto& kv : rows) kv.second.time_s = bench_times[i++];
  }
  for (const auto& kv : rows) rec.images_results.push_back(kv.second);

  ExperimentDb db = ExperimentDb::Open(db_path);
  return db.AddRun(rec);
}

}  // namespace testbed
