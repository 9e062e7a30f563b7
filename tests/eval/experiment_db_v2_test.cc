// Schema version 2 of the experiment database: a version-1 file (made with the version-1
// schema's own SQL) is migrated in place with every row kept; studies; the per-study
// queue (a set once per study), objectives, ranking; runs linked to a claimed set.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>
#include <sqlite3.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "eval/experiment_db.h"
#include "tests/test_util.h"

namespace testbed {
namespace {

namespace fs = std::filesystem;
using testbed::test::ReadFile;
using testbed::test::TempDir;
using nlohmann::json;

// The version-1 schema exactly as version-1 builds created it.
const char* const kV1Schema = R"sql(
CREATE TABLE schema_version (version INTEGER NOT NULL);
INSERT INTO schema_version (version) VALUES (1);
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
)sql";

// Rows a version-1 build would have written: two sets (one done, linked to run 2; one
// invalid), two runs (a bench and a sweep), their scores and image rows.
const char* const kV1Rows = R"sql(
INSERT INTO param_sets (id, detector, params_json, hash, status, note, run_id, created_utc, updated_utc) VALUES
  (1, 'ppf', '{"step":0.05}', 'h1', 'done', NULL, 2, '2024-01-01T00:00:00Z', '2024-01-01T00:01:00Z'),
  (5, 'ppf', '{"step":-1}', 'h5', 'invalid', 'step out of range', NULL, '2024-01-01T00:00:00Z', '2024-01-01T00:02:00Z');
INSERT INTO runs (id, created_utc, kind, preset, detector, seed, scenes, images, params_id, run_dir, git, note,
                  scores_json, bench_json) VALUES
  (1, '2024-01-01T00:00:00Z', 'bench', 'tabletop_basic', 'null', 7, 2, 2, NULL, '/r/1', 'v1', NULL,
   '{"recall":0.0}', '{"kind":"bench"}'),
  (2, '2024-01-02T00:00:00Z', 'sweep', 'tiny_test', 'ppf', 3, 1, 1, 1, '/r/2', NULL, 'n',
   '{"recall":0.75,"precision":0.5}', NULL);
INSERT INTO scores (run_id, key, value) VALUES (1, 'recall', 0.0), (2, 'recall', 0.75), (2, 'precision', 0.5),
  (2, 'breakdowns.object.3.recall', 1.0);
INSERT INTO image_results (run_id, scene_id, im_id, time_s, n_estimates, max_score, mean_score) VALUES
  (1, 0, 0, 0.01, 0, 0, 0), (1, 1, 0, 0.02, 0, 0, 0), (2, 0, 0, NULL, 3, 0.9, 0.6);
)sql";

void Exec(const fs::path& db, const std::string& sql) {
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
  char* err = nullptr;
  const int rc = sqlite3_exec(h, sql.c_str(), nullptr, nullptr, &err);
  EXPECT_EQ(rc, SQLITE_OK) << (err ? err : "");
  sqlite3_free(err);
  sqlite3_close(h);
}

std::int64_t Count(const fs::path& db, const std::string& sql) {
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(h, sql.c_str(), -1, &s, nullptr), SQLITE_OK) << sql;
  std::int64_t n = -1;
  if (sqlite3_step(s) == SQLITE_ROW) n = sqlite3_column_int64(s, 0);
  sqlite3_finalize(s);
  sqlite3_close(h);
  return n;
}

Study MakeStudy(const std::string& name, const std::string& detector = "gt-perturbed") {
  Study s;
  s.name = name;
  s.detector = detector;
  s.preset = "tiny_test";
  s.scenes = 4;
  s.seed = 3;
  s.objective = "recall";
  s.dataset_dir = "/data/" + name;
  s.dir = "/studies/" + name;
  return s;
}

TEST(ExperimentDbV2, MigratesVersion1FileKeepingEveryRow) {
  const fs::path dir = TempDir("migrate");
  const fs::path db_path = dir / "v1.sqlite";
  Exec(db_path, kV1Schema);
  std::string rows = kV1Rows;
  rows.replace(rows.find("'h1'"), 4, "'" + Sha1Hex(R"({"step":0.05})") + "'");  // as version 1 hashed it
  Exec(db_path, rows);
  ASSERT_EQ(Count(db_path, "SELECT MAX(version) FROM schema_version"), 1);
  {
    ExperimentDb db = ExperimentDb::Open(db_path);
    EXPECT_EQ(db.SchemaVersion(), kExperimentDbSchemaVersion);  // 1 -> 2 -> 3
    const std::vector<RunRow> runs = db.ListRuns();
    ASSERT_EQ(runs.size(), 2u);
    EXPECT_EQ(runs[0].kind, RunKind::kBench);
    EXPECT_EQ(runs[0].git, "v1");
    EXPECT_EQ(runs[0].scores.at("recall"), 0.0);
    EXPECT_EQ(runs[1].kind, RunKind::kSweep);
    EXPECT_EQ(*runs[1].params_id, 1);
    EXPECT_EQ(runs[1].params_json, R"({"step":0.05})");
    EXPECT_EQ(runs[1].study, "");
    EXPECT_EQ(runs[1].scores.size(), 3u);  // dropping the old runs table cascaded nothing
    EXPECT_EQ(runs[1].scores.at("breakdowns.object.3.recall"), 1.0);
    EXPECT_EQ(db.ImageResults(1).size(), 2u);
    EXPECT_EQ(db.ImageResults(2).size(), 1u);
    EXPECT_EQ(db.ImageResults(2)[0].n_estimates, 3);

    const std::vector<ParamSet> sets = db.ListParamSets();
    ASSERT_EQ(sets.size(), 2u);
    EXPECT_EQ(sets[0].id, 1);
    EXPECT_EQ(sets[0].study, "");
    EXPECT_EQ(sets[0].status, ParamStatus::kDone);
    EXPECT_EQ(*sets[0].run_id, 2);
    EXPECT_FALSE(sets[0].objective);
    EXPECT_EQ(sets[1].id, 5);
    EXPECT_EQ(sets[1].status, ParamStatus::kInvalid);
    EXPECT_EQ(sets[1].note, "step out of range");
    // The old (detector, hash) row is still found; new ids continue after the old ones.
    EXPECT_EQ(db.Enqueue("ppf", R"({"step": 0.05})"), 1);
    EXPECT_GT(db.Enqueue("ppf", R"({"step": 0.07})"), 5);

    // Version 2 features on the migrated file: the new kinds, studies, per-study sets.
    RunRecord rec;
    rec.kind = RunKind::kOptimize;
    rec.detector = "ppf";
    rec.scores_json = R"({"recall": 0.5})";
    const std::int64_t r3 = db.AddRun(rec);
    EXPECT_GT(r3, 2);
    rec.kind = RunKind::kExperiment;
    EXPECT_EQ(db.GetRun(db.AddRun(rec)).kind, RunKind::kExperiment);
    db.CreateStudy(MakeStudy("ppf_study", "ppf"));
    bool inserted = false;
    const std::int64_t in_study = db.Enqueue("ppf", R"({"step": 0.05})", "ppf_study", &inserted);
    EXPECT_TRUE(inserted);
    EXPECT_NE(in_study, 1);  // the same params are another set in a study
  }
  EXPECT_EQ(Count(db_path, "SELECT MAX(version) FROM schema_version"), kExperimentDbSchemaVersion);
  EXPECT_EQ(Count(db_path, "SELECT COUNT(*) FROM scores WHERE run_id = 2"), 3);
  // The rebuilt tables keep their foreign keys: scores of a deleted run go with it.
  Exec(db_path, "PRAGMA foreign_keys=ON; DELETE FROM runs WHERE id = 1;");
  EXPECT_EQ(Count(db_path, "SELECT COUNT(*) FROM scores WHERE run_id = 1"), 0);
  EXPECT_EQ(Count(db_path, "SELECT COUNT(*) FROM image_results WHERE run_id = 1"), 0);
  EXPECT_EQ(Count(db_path, "SELECT COUNT(*) FROM image_results WHERE run_id = 2"), 1);
  // Reopening migrates nothing more.
  ExperimentDb again = ExperimentDb::Open(db_path);
  EXPECT_EQ(again.SchemaVersion(), kExperimentDbSchemaVersion);
  EXPECT_EQ(Count(db_path, "SELECT COUNT(*) FROM schema_version"), kExperimentDbSchemaVersion);  // a row each
}

TEST(ExperimentDbV2, StudiesAndPerStudyQueue) {
  const fs::path dir = TempDir("studies");
  ExperimentDb db = ExperimentDb::Open(dir / "exp.sqlite");
  const Study a = db.CreateStudy(MakeStudy("a"));
  EXPECT_FALSE(a.created_utc.empty());
  EXPECT_EQ(db.CreateStudy(MakeStudy("a")).created_utc, a.created_utc);  // same spec: the stored one
  Study other = MakeStudy("a");
  other.scenes = 5;
  try {
    db.CreateStudy(other);
    FAIL() << "a study with another validation set was accepted under the same name";
  } catch (const ExperimentDbError& e) {
    EXPECT_NE(std::string(e.what()).find("validation set"), std::string::npos) << e.what();
  }
  EXPECT_THROW(db.CreateStudy(MakeStudy("bad name")), ExperimentDbError);
  Study b = MakeStudy("b");
  b.objective = "time_per_image_s";
  b.minimize = true;
  db.CreateStudy(b);
  ASSERT_EQ(db.ListStudies().size(), 2u);
  const Study got = db.GetStudy("b");
  EXPECT_TRUE(got.minimize);
  EXPECT_EQ(got.scenes, 4);
  EXPECT_EQ(got.seed, 3);
  EXPECT_EQ(got.dataset_dir, "/data/b");
  EXPECT_THROW(db.GetStudy("c"), ExperimentDbError);
  EXPECT_THROW(db.Enqueue("gt-perturbed", "{}", "c"), ExperimentDbError);  // no such study
  EXPECT_THROW(db.Enqueue("ppf", "{}", "a"), ExperimentDbError);           // another detector

  bool inserted = false;
  const std::int64_t a1 = db.Enqueue("gt-perturbed", R"({"t": 1})", "a", &inserted);
  EXPECT_TRUE(inserted);
  EXPECT_EQ(db.Enqueue("gt-perturbed", R"({ "t":1 })", "a", &inserted), a1);
  EXPECT_FALSE(inserted);
  const std::int64_t b1 = db.Enqueue("gt-perturbed", R"({"t": 1})", "b");
  EXPECT_NE(b1, a1);
  const std::int64_t a2 = db.Enqueue("gt-perturbed", R"({"t": 2})", "a");
  const std::int64_t a3 = db.Enqueue("gt-perturbed", R"({"t": 3})", "a");
  const std::int64_t a4 = db.Enqueue("gt-perturbed", R"({"t": 4})", "a");
  EXPECT_EQ(a2, a1 + 2);  // dense ids: an existing set does not use one up

  // Claims stay inside the study.
  std::optional<ParamSet> p = db.ClaimNext("", "b");
  ASSERT_TRUE(p);
  EXPECT_EQ(p->id, b1);
  EXPECT_EQ(p->study, "b");
  EXPECT_FALSE(db.ClaimNext("", "b"));
  for (std::int64_t id : {a1, a2, a3}) {
    p = db.ClaimNext("gt-perturbed", "a");
    ASSERT_TRUE(p);
    EXPECT_EQ(p->id, id);
  }
  // A run linked to the claimed set, with its objective.
  RunRecord rec;
  rec.kind = RunKind::kOptimize;
  rec.detector = "gt-perturbed";
  rec.params_json = R"({"t": 1, "u": 0})";  // what bench.json says; the link is params_id
  rec.params_id = a1;
  rec.scores_json = R"({"recall": 0.5})";
  const std::int64_t r1 = db.AddRun(rec);
  db.MarkDone(a1, r1, 0.5);
  rec.params_id = a2;
  const std::int64_t r2 = db.AddRun(rec);
  db.MarkDone(a2, r2, 0.75);
  db.MarkInvalid(a3, "t out of range");
  rec.params_id = 999;
  EXPECT_THROW(db.AddRun(rec), ExperimentDbError);

  const RunRow run = db.GetRun(r1);
  EXPECT_EQ(*run.params_id, a1);
  EXPECT_EQ(run.study, "a");
  EXPECT_EQ(run.params_json, R"({"t":1})");
  EXPECT_EQ(*db.GetParamSet(a2).objective, 0.75);
  EXPECT_EQ(db.ListParamSets(ParamSetFilter{"a", "", ParamStatus::kDone}).size(), 2u);
  EXPECT_EQ(db.ListParamSets(ParamSetFilter{"", "gt-perturbed", std::nullopt}).size(), 5u);

  // Ranking: done by objective (max), then queued, then invalid.
  const std::vector<ParamSet> ranked = db.RankedParamSets("a");
  ASSERT_EQ(ranked.size(), 4u);
  EXPECT_EQ(ranked[0].id, a2);
  EXPECT_EQ(ranked[1].id, a1);
  EXPECT_EQ(ranked[2].id, a4);
  EXPECT_EQ(ranked[3].id, a3);
  EXPECT_EQ(db.BestParamSet("a")->id, a2);
  // Minimising study: the lower objective wins.
  db.MarkDone(b1, std::nullopt, 0.2);
  const std::int64_t b2 = db.Enqueue("gt-perturbed", R"({"t": 2})", "b");
  ASSERT_TRUE(db.ClaimNext("", "b"));
  db.MarkDone(b2, std::nullopt, 0.1);
  EXPECT_EQ(db.BestParamSet("b")->id, b2);
  // A set given up on goes back to the queue.
  db.Requeue(a4);
  EXPECT_EQ(db.GetParamSet(a4).status, ParamStatus::kQueued);
}

// Schema version 3 on SQLite: the same leases as PostgreSQL (tests/tools/
// experiment_db_pg_cli_test.cc): a set whose lease ran out is claimed again, the lost
// claim can neither renew nor write, the new one finishes it once.
TEST(ExperimentDbV3, LeaseExpiresAndRequeuesLostClaimCannotWrite) {
  const fs::path dir = TempDir("lease");
  ExperimentDb db = ExperimentDb::Open(dir / "exp.sqlite");
  db.CreateStudy(MakeStudy("a"));
  const std::int64_t a1 = db.Enqueue("gt-perturbed", R"({"t": 1})", "a");
  const std::int64_t a2 = db.Enqueue("gt-perturbed", R"({"t": 2})", "a");
  ClaimOptions o;
  o.lease_s = 0.4;
  o.worker = "w1";
  const std::optional<ParamSet> c1 = db.ClaimNext("", "a", o);
  ASSERT_TRUE(c1);
  EXPECT_EQ(c1->id, a1);
  EXPECT_EQ(c1->attempts, 1);
  EXPECT_EQ(c1->worker.rfind("w1/", 0), 0u) << c1->worker;
  ASSERT_TRUE(c1->lease_until_s);
  ExperimentDb other = ExperimentDb::Open(dir / "exp.sqlite");
  o.worker.clear();
  const std::optional<ParamSet> c2 = other.ClaimNext("", "a", o);
  ASSERT_TRUE(c2);
  EXPECT_EQ(c2->id, a2);
  EXPECT_TRUE(other.RenewLease(*c2, 60));
  EXPECT_FALSE(other.ClaimNext("", "a", o));
  const std::optional<double> to_end = db.SecondsToLeaseEnd("", "a");
  ASSERT_TRUE(to_end);
  EXPECT_LE(*to_end, 0.4 + 0.05);
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  const std::optional<ParamSet> again = other.ClaimNext("", "a", o);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->id, a1);
  EXPECT_EQ(again->attempts, 2);
  EXPECT_FALSE(db.RenewLease(*c1, 60));
  RunRecord run;
  run.kind = RunKind::kOptimize;
  run.detector = "gt-perturbed";
  run.scores_json = R"({"recall": 0.5})";
  EXPECT_FALSE(db.FinishClaim(*c1, run, 0.5));
  const std::optional<std::int64_t> rid = other.FinishClaim(*again, run, 0.5);
  ASSERT_TRUE(rid);
  EXPECT_FALSE(other.FinishClaim(*again, run, 0.5));
  EXPECT_EQ(db.GetParamSet(a1).status, ParamStatus::kDone);
  EXPECT_EQ(db.GetParamSet(a1).run_id, rid);
  EXPECT_FALSE(db.GetParamSet(a1).lease_until_s);
  EXPECT_EQ(db.ListRuns().size(), 1u);
  EXPECT_FALSE(db.SecondsToLeaseEnd("", "b"));  // nothing running there
}

}  // namespace
}  // namespace testbed
