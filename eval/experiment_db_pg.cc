// The experiment database's PostgreSQL backend over libpq (see experiment_db_sql.h).
// Built only when CMake finds libpq (eval/CMakeLists.txt); otherwise OpenPostgres throws.
#include <cstdlib>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "eval/experiment_db.h"
#include "eval/experiment_db_sql.h"

#ifdef TESTBED_HAVE_LIBPQ
#include <libpq-fe.h>
#endif

namespace testbed::db_sql {

#ifndef TESTBED_HAVE_LIBPQ

bool PostgresAvailable() { return false; }

std::unique_ptr<Connection> OpenPostgres(const std::string&, const std::string& name, bool) {
  throw ExperimentDbError(name +
                          ": this testbed was built without PostgreSQL (libpq-dev was not found by CMake; "
                          "install it, tools/install_deps.sh, and rebuild)");
}

#else

namespace {

// Schema version 3 in PostgreSQL's types (ids BIGSERIAL, reals DOUBLE PRECISION); the
// same tables, columns and constraints as SQLite's after its migrations.
const char* const kSchema = R"sql(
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
CREATE TABLE param_sets (
  id BIGSERIAL PRIMARY KEY,
  study TEXT NOT NULL DEFAULT '',
  detector TEXT NOT NULL,
  params_json TEXT NOT NULL,
  hash TEXT NOT NULL,
  status TEXT NOT NULL DEFAULT 'queued' CHECK (status IN ('queued','running','done','invalid')),
  note TEXT,
  run_id BIGINT,
  objective DOUBLE PRECISION,
  created_utc TEXT NOT NULL,
  updated_utc TEXT NOT NULL,
  lease_until DOUBLE PRECISION,
  worker TEXT,
  attempts INTEGER NOT NULL DEFAULT 0,
  UNIQUE (study, detector, hash)
);
CREATE INDEX param_sets_status ON param_sets(status, id);
CREATE INDEX param_sets_study ON param_sets(study, status, id);
CREATE TABLE runs (
  id BIGSERIAL PRIMARY KEY,
  created_utc TEXT NOT NULL,
  kind TEXT NOT NULL CHECK (kind IN ('bench','eval','sweep','optimize','experiment')),
  preset TEXT,
  detector TEXT,
  seed BIGINT,
  scenes INTEGER,
  images INTEGER,
  params_id BIGINT REFERENCES param_sets(id),
  run_dir TEXT,
  git TEXT,
  note TEXT,
  scores_json TEXT NOT NULL,
  bench_json TEXT
);
CREATE INDEX runs_detector ON runs(detector);
CREATE INDEX runs_preset ON runs(preset);
CREATE INDEX runs_params ON runs(params_id);
CREATE TABLE scores (
  run_id BIGINT NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  key TEXT NOT NULL,
  value DOUBLE PRECISION,
  PRIMARY KEY (run_id, key)
);
CREATE INDEX scores_key ON scores(key, value);
CREATE TABLE image_results (
  run_id BIGINT NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  scene_id INTEGER NOT NULL,
  im_id INTEGER NOT NULL,
  time_s DOUBLE PRECISION,
  n_estimates INTEGER NOT NULL,
  max_score DOUBLE PRECISION,
  mean_score DOUBLE PRECISION,
  PRIMARY KEY (run_id, scene_id, im_id)
);
)sql";
constexpr int kPgSchemaVersion = 3;
static_assert(kPgSchemaVersion == kExperimentDbSchemaVersion, "the PostgreSQL schema follows SQLite's");

// Any advisory-lock key, the same in every process: the schema is made by one at a time.
constexpr long long kSchemaLockKey = 0x7465737462656431LL;  // "testbed1"

std::string OneLine(const char* msg) {
  std::string m = msg ? msg : "";
  while (!m.empty() && (m.back() == '\n' || m.back() == ' ')) m.pop_back();
  for (char& c : m) {
    if (c == '\n') c = ' ';
  }
  return m;
}

// '?' placeholders (outside quotes) -> $1, $2, ...; *count gets how many.
std::string NumberPlaceholders(const std::string& sql, int* count) {
  std::string out;
  char quote = 0;
  *count = 0;
  for (char c : sql) {
    if (quote) {
      if (c == quote) quote = 0;
    } else if (c == '\'' || c == '"') {
      quote = c;
    } else if (c == '?') {
      out += "$" + std::to_string(++*count);
      continue;
    }
    out += c;
  }
  return out;
}

class PgStatement : public Statement {
 public:
  PgStatement(PGconn* conn, const std::string& sql, const std::string& name, std::int64_t* changes)
      : conn_(conn), name_(name), changes_(changes) {
    sql_ = NumberPlaceholders(sql, &n_params_);
    params_.resize(n_params_);
  }
  ~PgStatement() override { Clear(); }

  void BindInt(int i, std::int64_t v) override { Set(i, std::to_string(v)); }
  void BindDouble(int i, double v) override {
    char b[40];
    std::snprintf(b, sizeof(b), "%.17g", v);  // round trip
    Set(i, b);
  }
  void BindText(int i, const std::string& v) override { Set(i, v); }
  void BindNull(int i) override { Set(i, std::nullopt); }

  bool Step() override {
    if (!res_) Execute();
    ++row_;
    return row_ < PQntuples(res_);
  }
  void Reset() override { Clear(); }
  bool IsNull(int c) const override { return PQgetisnull(res_, row_, c) != 0; }
  std::int64_t Int(int c) const override { return std::strtoll(PQgetvalue(res_, row_, c), nullptr, 10); }
  double Double(int c) const override { return std::strtod(PQgetvalue(res_, row_, c), nullptr); }
  std::string Text(int c) const override {
    return std::string(PQgetvalue(res_, row_, c), static_cast<std::size_t>(PQgetlength(res_, row_, c)));
  }

 private:
  void Set(int i, std::optional<std::string> v) {
    if (i < 1 || i > n_params_) {
      throw ExperimentDbError(name_ + ": SQL bind failed: parameter " + std::to_string(i) + " of " +
                              std::to_string(n_params_) + " in: " + sql_);
    }
    params_[i - 1] = std::move(v);
  }
  void Execute() {
    std::vector<const char*> values(params_.size());
    for (std::size_t i = 0; i < params_.size(); ++i) values[i] = params_[i] ? params_[i]->c_str() : nullptr;
    res_ = PQexecParams(conn_, sql_.c_str(), n_params_, nullptr, values.data(), nullptr, nullptr, 0);
    const ExecStatusType st = res_ ? PQresultStatus(res_) : PGRES_FATAL_ERROR;
    if (st != PGRES_TUPLES_OK && st != PGRES_COMMAND_OK) {
      const std::string msg = OneLine(res_ ? PQresultErrorMessage(res_) : PQerrorMessage(conn_));
      Clear();
      throw ExperimentDbError(name_ + ": " + msg);
    }
    const char* n = PQcmdTuples(res_);
    *changes_ = (n && *n) ? std::strtoll(n, nullptr, 10) : 0;
    row_ = -1;
  }
  void Clear() {
    if (res_) PQclear(res_);
    res_ = nullptr;
    row_ = -1;
  }

  PGconn* conn_;
  std::string sql_, name_;
  int n_params_ = 0;
  std::vector<std::optional<std::string>> params_;
  PGresult* res_ = nullptr;
  int row_ = -1;
  std::int64_t* changes_;
};

void IgnoreNotice(void*, const char*) {}  // "relation ... already exists, skipping"

class PgConnection : public Connection {
 public:
  PgConnection(const std::string& url, const std::string& name) : name_(name) {
    conn_ = PQconnectdb(url.c_str());
    if (!conn_ || PQstatus(conn_) != CONNECTION_OK) {
      const std::string msg = conn_ ? OneLine(PQerrorMessage(conn_)) : "out of memory";
      if (conn_) PQfinish(conn_);
      conn_ = nullptr;
      throw ExperimentDbError(name_ + ": cannot connect: " + msg);
    }
    PQsetNoticeProcessor(conn_, IgnoreNotice, nullptr);
  }
  ~PgConnection() override {
    if (conn_) PQfinish(conn_);
  }
  void Exec(const std::string& sql) override {
    PGresult* r = PQexec(conn_, sql.c_str());
    const ExecStatusType st = r ? PQresultStatus(r) : PGRES_FATAL_ERROR;
    const std::string msg = OneLine(r ? PQresultErrorMessage(r) : PQerrorMessage(conn_));
    if (r) PQclear(r);
    if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) throw ExperimentDbError(name_ + ": " + msg);
  }
  std::unique_ptr<Statement> Prepare(const std::string& sql) override {
    return std::make_unique<PgStatement>(conn_, sql, name_, &changes_);
  }
  void Begin() override { Exec("BEGIN"); }
  void Rollback() noexcept override {
    PGresult* r = PQexec(conn_, "ROLLBACK");
    if (r) PQclear(r);
  }
  std::int64_t Changes() const override { return changes_; }
  const char* NowEpochSql() const override { return "extract(epoch from clock_timestamp())::double precision"; }
  const char* ForUpdateSql(bool skip_locked) const override {
    return skip_locked ? " FOR UPDATE SKIP LOCKED" : " FOR UPDATE";
  }

 private:
  PGconn* conn_ = nullptr;
  std::string name_;
  std::int64_t changes_ = 0;
};

// The tables, made by the first process to get here (an advisory lock serialises
// several workers opening a new database at once).
void EnsureSchema(PgConnection& c, const std::string& name, bool create) {
  c.Begin();
  try {
    c.Exec("SELECT pg_advisory_xact_lock(" + std::to_string(kSchemaLockKey) + ")");
    std::unique_ptr<Statement> s = c.Prepare("SELECT to_regclass('schema_version') IS NOT NULL");
    const bool have = s->Step() && s->Text(0) == "t";
    int version = 0;
    if (have) {
      std::unique_ptr<Statement> v = c.Prepare("SELECT MAX(version) FROM schema_version");
      if (v->Step() && !v->IsNull(0)) version = static_cast<int>(v->Int(0));
    }
    if (version > kPgSchemaVersion) {
      throw ExperimentDbError(name + ": schema version " + std::to_string(version) + " is newer than this build's " +
                              std::to_string(kPgSchemaVersion) + " (update the testbed)");
    }
    if (version == 0) {
      if (!create) {
        throw ExperimentDbError(name + ": no experiment database in it (no schema_version table; a command "
                                       "that creates it, e.g. testbed optimize init, makes the tables)");
      }
      c.Exec("CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL)");
      c.Exec(kSchema);
      c.Exec("INSERT INTO schema_version (version) VALUES (" + std::to_string(kPgSchemaVersion) + ")");
    } else if (version < kPgSchemaVersion) {
      throw ExperimentDbError(name + ": schema version " + std::to_string(version) +
                              " (PostgreSQL databases start at version " + std::to_string(kPgSchemaVersion) + ")");
    }
    c.Exec("COMMIT");
  } catch (...) {
    c.Rollback();
    throw;
  }
}

}  // namespace

bool PostgresAvailable() { return true; }

std::unique_ptr<Connection> OpenPostgres(const std::string& url, const std::string& name, bool create) {
  auto c = std::make_unique<PgConnection>(url, name);
  EnsureSchema(*c, name, create);
  return c;
}

#endif  // TESTBED_HAVE_LIBPQ

}  // namespace testbed::db_sql
