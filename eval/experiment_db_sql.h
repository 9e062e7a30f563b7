#pragma once
// Internal to eval/ (not a public header, not installed): the SQL connection the
// experiment database (eval/experiment_db.h) runs on. Two backends: SQLite (a file, the
// embedded default; eval/experiment_db.cc) and PostgreSQL (a postgresql:// URL, through
// libpq; eval/experiment_db_pg.cc, built only when libpq is found). The queries of
// experiment_db.cc are written once in the SQL both accept: '?' placeholders numbered in
// order of appearance (PostgreSQL's $1, $2, ... are made from them), ON CONFLICT upserts,
// RETURNING; what differs (the schema's DDL, "now" as epoch seconds, row locks) comes from
// the connection.
#include <cstdint>
#include <memory>
#include <string>

namespace testbed::db_sql {

// A prepared statement. Parameters are 1-based, columns 0-based (as in SQLite).
class Statement {
 public:
  virtual ~Statement() = default;
  virtual void BindInt(int i, std::int64_t v) = 0;
  virtual void BindDouble(int i, double v) = 0;
  virtual void BindText(int i, const std::string& v) = 0;
  virtual void BindNull(int i) = 0;
  // Runs the statement on the first call after binding / Reset; true while a row is
  // available. Throws ExperimentDbError with the server's message.
  virtual bool Step() = 0;
  // Ready to run again (bindings may be replaced).
  virtual void Reset() = 0;
  virtual bool IsNull(int c) const = 0;
  virtual std::int64_t Int(int c) const = 0;
  virtual double Double(int c) const = 0;
  virtual std::string Text(int c) const = 0;
};

class Connection {
 public:
  virtual ~Connection() = default;
  // One or more statements without results (DDL, BEGIN, COMMIT).
  virtual void Exec(const std::string& sql) = 0;
  virtual std::unique_ptr<Statement> Prepare(const std::string& sql) = 0;
  // Starts a write transaction: SQLite BEGIN IMMEDIATE (the file's write lock now, so two
  // claimers serialise), PostgreSQL BEGIN (row locks serialise them).
  virtual void Begin() = 0;
  virtual void Rollback() noexcept = 0;
  // Rows inserted / updated / deleted by the last statement that ran to its end.
  virtual std::int64_t Changes() const = 0;
  // An SQL expression: seconds since 1970 (a double) on the server's clock, so leases
  // of workers on several machines compare on one clock.
  virtual const char* NowEpochSql() const = 0;
  // Appended to a SELECT that picks rows to update: PostgreSQL "FOR UPDATE [SKIP
  // LOCKED]", SQLite "" (its write transaction holds the whole file).
  virtual const char* ForUpdateSql(bool skip_locked) const = 0;
};

// libpq available in this build (eval/experiment_db_pg.cc compiled).
bool PostgresAvailable();

// Connects to `url` (postgresql://user@host:port/dbname, any libpq connection URI) and
// brings its schema to kExperimentDbSchemaVersion (creating the tables when `create`);
// `name` (the URL without its password) names the database in messages. Throws
// ExperimentDbError.
std::unique_ptr<Connection> OpenPostgres(const std::string& url, const std::string& name, bool create);

}  // namespace testbed::db_sql
