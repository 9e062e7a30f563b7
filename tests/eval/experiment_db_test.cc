// The experiment database: schema, RecordRun from a run folder, list / show round trip,
// the parameter-set queue, and two processes writing one file.
#include "eval/experiment_db.h"

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>
#include "tests/test_util.h"

namespace testbed {
namespace {

namespace fs = std::filesystem;
using testbed::test::ReadFile;
using testbed::test::TempDir;
using nlohmann::json;

void Write(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file) << text;
}

// A run folder as `testbed bench` writes it (no dataset: image rows come from the results).
json BenchJson() {
  return json{{"preset", "tabletop_basic"},
              {"detector", "gt-perturbed"},
              {"params", {{"sigma_t_m", 0.005}, {"sigma_r_deg", 2.0}, {"drop", 0.1}}},
              {"seed", 7},
              {"scenes", 1},
              {"images", 3},
              {"time_per_image_s", {0.011, 0.013, 0.017}},
              {"time_s", {{"generate", 0.8}, {"detect", 0.04}, {"eval", 0.3}}},
              {"dataset", "dataset/"},
              {"git", "v0.1-12-gabcdef"}};
}

json ScoresJson() {
  return json{{"bop19_average_recall", 0.8125},
              {"bop19_average_recall_vsd", 0.75},
              {"bop19_average_recall_mssd", 0.85},
              {"bop19_average_recall_mspd", 0.8375},
              {"precision", 0.9},
              {"recall", 0.8},
              {"time_per_image_s", 0.013},
              {"images", 3},
              {"breakdowns",
               {{"object", {{"1", {{"recall", 0.5}}}, {"4", {{"recall", 1.0}}}}},
                {"visibility", {{"0.0-0.5", {{"recall", 0.25}}}, {"0.5-1.0", {{"recall", 0.95}}}}}}},
              {"pr_curve", json::array({{{"recall", 0.1}, {"precision", 1.0}, {"threshold", 0.9}}})}};
}

const char* kResultsCsv =
    "scene_id,im_id,obj_id,score,R,t,time\n"
    "0,0,1,0.9,1 0 0 0 1 0 0 0 1,0 0 700,0.011\n"
    "0,0,4,0.5,1 0 0 0 1 0 0 0 1,10 0 700,0.011\n"
    "0,1,4,0.7,1 0 0 0 1 0 0 0 1,0 10 700,0.013\n"
    "0,2,1,0.3,1 0 0 0 1 0 0 0 1,0 0 800,0.017\n";

fs::path MakeRunFolder(const fs::path& root, bool with_bench = true) {
  fs::create_directories(root);
  if (with_bench) Write(root / "bench.json", BenchJson().dump(2));
  Write(root / "SCORES.json", ScoresJson().dump(2));
  Write(root / "results.csv", kResultsCsv);
  return root;
}

std::set<std::string> Tables(const fs::path& db) {
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
  std::set<std::string> out;
  sqlite3_stmt* s = nullptr;
  sqlite3_prepare_v2(h, "SELECT name FROM sqlite_master WHERE type = 'table'", -1, &s, nullptr);
  while (sqlite3_step(s) == SQLITE_ROW) out.insert(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)));
  sqlite3_finalize(s);
  sqlite3_close(h);
  return out;
}

TEST(ExperimentDb, CreatesSchemaAndReopens) {
  const fs::path dir = TempDir("schema");
  const fs::path db_path = dir / "sub" / "exp.sqlite";
  {
    ExperimentDb db = ExperimentDb::Open(db_path);
    EXPECT_EQ(db.SchemaVersion(), kExperimentDbSchemaVersion);
  }
  const std::set<std::string> tables = Tables(db_path);
  for (const char* t : {"runs", "param_sets", "scores", "image_results", "schema_version", "studies"}) {
    EXPECT_TRUE(tables.count(t)) << t;
  }
  {
    ExperimentDb db = ExperimentDb::Open(db_path);  // no second migration
    EXPECT_EQ(db.SchemaVersion(), kExperimentDbSchemaVersion);
    EXPECT_TRUE(db.ListRuns().empty());
  }
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(db_path.c_str(), &h), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  sqlite3_prepare_v2(h, "SELECT COUNT(*) FROM schema_version", -1, &s, nullptr);
  ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
  EXPECT_EQ(sqlite3_column_int(s, 0), kExperimentDbSchemaVersion);  // one row per migration, once
  sqlite3_finalize(s);
  sqlite3_prepare_v2(h, "PRAGMA journal_mode", -1, &s, nullptr);
  ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)), "wal");
  sqlite3_finalize(s);
  // A file from a newer build is refused.
  sqlite3_exec(h, "INSERT INTO schema_version (version) VALUES (99)", nullptr, nullptr, nullptr);
  sqlite3_close(h);
  try {
    ExperimentDb::Open(db_path);
    FAIL() << "newer schema accepted";
  } catch (const ExperimentDbError& e) {
    EXPECT_NE(std::string(e.what()).find("schema version 99"), std::string::npos) << e.what();
  }
}

TEST(ExperimentDb, MissingFileWithoutCreateAndNotADatabase) {
  const fs::path dir = TempDir("missing");
  ExperimentDbOptions no_create;
  no_create.create = false;
  try {
    ExperimentDb::Open(dir / "nope.sqlite", no_create);
    FAIL();
  } catch (const ExperimentDbError& e) {
    EXPECT_NE(std::string(e.what()).find("nope.sqlite"), std::string::npos);
  }
  EXPECT_FALSE(fs::exists(dir / "nope.sqlite"));
  Write(dir / "junk.sqlite", std::string(4096, 'x'));
  EXPECT_THROW(ExperimentDb::Open(dir / "junk.sqlite"), ExperimentDbError);
}

TEST(ExperimentDb, RecordRunRoundTrip) {
  const fs::path dir = TempDir("record");
  const fs::path run = MakeRunFolder(dir / "run1");
  const fs::path db_path = dir / "exp.sqlite";
  const std::int64_t id = RecordRun(db_path, run);
  EXPECT_GT(id, 0);

  ExperimentDb db = ExperimentDb::Open(db_path);
  const RunRow r = db.GetRun(id);
  EXPECT_EQ(r.kind, RunKind::kBench);
  EXPECT_EQ(r.preset, "tabletop_basic");
  EXPECT_EQ(r.detector, "gt-perturbed");
  ASSERT_TRUE(r.seed);
  EXPECT_EQ(*r.seed, 7);
  ASSERT_TRUE(r.scenes && r.images);
  EXPECT_EQ(*r.scenes, 1);
  EXPECT_EQ(*r.images, 3);
  EXPECT_EQ(r.git, "v0.1-12-gabcdef");
  EXPECT_EQ(r.run_dir, fs::absolute(run).lexically_normal().string());
  EXPECT_FALSE(r.created_utc.empty());
  // Params are stored canonically and linked to a done parameter set.
  ASSERT_TRUE(r.params_id);
  EXPECT_EQ(r.params_json, R"({"drop":0.1,"sigma_r_deg":2.0,"sigma_t_m":0.005})");
  const ParamSet p = db.GetParamSet(*r.params_id);
  EXPECT_EQ(p.status, ParamStatus::kDone);
  EXPECT_EQ(p.hash, Sha1Hex(r.params_json));
  // Scores: the JSON and the flattened table agree with the file.
  EXPECT_EQ(json::parse(r.scores_json), ScoresJson());
  EXPECT_DOUBLE_EQ(r.scores.at("bop19_average_recall"), 0.8125);
  EXPECT_DOUBLE_EQ(r.scores.at("breakdowns.object.4.recall"), 1.0);
  EXPECT_DOUBLE_EQ(r.scores.at("breakdowns.visibility.0.0-0.5.recall"), 0.25);
  EXPECT_FALSE(r.scores.count("pr_curve"));  // curves stay in scores_json only
  EXPECT_FALSE(r.scores.count("success_rate"));  // absent stays absent
  // Per image: estimates from the CSV, times from bench.json's list.
  const std::vector<ImageResultRow> images = db.ImageResults(id);
  ASSERT_EQ(images.size(), 3u);
  EXPECT_EQ(images[0].im_id, 0);
  EXPECT_EQ(images[0].n_estimates, 2);
  EXPECT_DOUBLE_EQ(images[0].max_score, 0.9);
  EXPECT_DOUBLE_EQ(images[0].mean_score, 0.7);
  EXPECT_DOUBLE_EQ(images[2].time_s, 0.017);
  EXPECT_EQ(images[2].n_estimates, 1);

  // ListRuns with filters.
  const std::int64_t id2 = RecordRun(db_path, MakeRunFolder(dir / "run2", /*with_bench=*/false));
  EXPECT_EQ(id2, id + 1);
  EXPECT_EQ(db.ListRuns().size(), 2u);
  RunFilter f;
  f.detector = "gt-perturbed";
  ASSERT_EQ(db.ListRuns(f).size(), 1u);
  EXPECT_EQ(db.ListRuns(f)[0].id, id);
  f = {};
  f.kind = RunKind::kEval;
  ASSERT_EQ(db.ListRuns(f).size(), 1u);
  EXPECT_EQ(db.ListRuns(f)[0].id, id2);
  EXPECT_TRUE(db.ListRuns(f)[0].detector.empty());
  EXPECT_EQ(*db.ListRuns(f)[0].images, 3);  // from SCORES.json
  f = {};
  f.preset = "nope";
  EXPECT_TRUE(db.ListRuns(f).empty());
  f = {};
  f.limit = 1;
  ASSERT_EQ(db.ListRuns(f).size(), 1u);
  EXPECT_EQ(db.ListRuns(f)[0].id, id2);  // the newest

  try {
    db.GetRun(12345);
    FAIL();
  } catch (const ExperimentDbError& e) {
    EXPECT_NE(std::string(e.what()).find("run 12345"), std::string::npos) << e.what();
  }
}

TEST(ExperimentDb, RecordRunErrorsNameFileAndField) {
  const fs::path dir = TempDir("errors");
  const fs::path db = dir / "exp.sqlite";
  const fs::path run = MakeRunFolder(dir / "run");
  json bench = BenchJson();
  bench["seed"] = "x";
  Write(run / "bench.json", bench.dump());
  try {
    RecordRun(db, run);
    FAIL();
  } catch (const ExperimentDbError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("bench.json"), std::string::npos) << m;
    EXPECT_NE(m.find("bench.json: /seed: must be an integer"), std::string::npos) << m;
  }
  bench = BenchJson();
  bench["time_per_image_s"] = {0.1, "slow"};
  Write(run / "bench.json", bench.dump());
  try {
    RecordRun(db, run);
    FAIL();
  } catch (const ExperimentDbError& e) {
    EXPECT_NE(std::string(e.what()).find("/time_per_image_s/1: "), std::string::npos) << e.what();
  }
  fs::remove(run / "SCORES.json");
  try {
    RecordRun(db, run);
    FAIL();
  } catch (const ExperimentDbError& e) {
    EXPECT_NE(std::string(e.what()).find("SCORES.json"), std::string::npos) << e.what();
  }
  Write(run / "SCORES.json", "{\"recall\": ");
  EXPECT_THROW(RecordRun(db, run), ExperimentDbError);
  // Nothing half-recorded.
  EXPECT_TRUE(ExperimentDb::Open(db).ListRuns().empty());
}

TEST(ExperimentDb, ParamQueueOrderAndStatus) {
  const fs::path dir = TempDir("queue");
  ExperimentDb db = ExperimentDb::Open(dir / "exp.sqlite");
  const std::int64_t a = db.Enqueue("ppf", R"({"step": 0.05, "votes": 3})");
  const std::int64_t b = db.Enqueue("linemod", R"({"threshold": 80})");
  const std::int64_t c = db.Enqueue("ppf", R"({"step": 0.02, "votes": 3})");
  // The same set again (other key order, spacing): the same row, not re-queued.
  EXPECT_EQ(db.Enqueue("ppf", R"({ "votes":3,"step":0.05 })"), a);
  EXPECT_NE(db.Enqueue("linemod", R"({"step": 0.05, "votes": 3})"), a);  // keyed by detector too
  EXPECT_THROW(db.Enqueue("ppf", "[1, 2]"), ExperimentDbError);
  EXPECT_THROW(db.Enqueue("ppf", "{bad"), std::invalid_argument);
  EXPECT_EQ(db.ListParamSets("ppf").size(), 2u);

  std::optional<ParamSet> p = db.ClaimNext("ppf");
  ASSERT_TRUE(p);
  EXPECT_EQ(p->id, a);
  EXPECT_EQ(p->status, ParamStatus::kRunning);
  EXPECT_EQ(p->params_json, R"({"step":0.05,"votes":3})");
  p = db.ClaimNext();  // any detector: the oldest queued
  ASSERT_TRUE(p);
  EXPECT_EQ(p->id, b);
  db.MarkInvalid(b, "threshold out of range");
  p = db.ClaimNext("ppf");
  ASSERT_TRUE(p);
  EXPECT_EQ(p->id, c);
  EXPECT_FALSE(db.ClaimNext("ppf"));
  db.MarkDone(a, std::int64_t{42});

  EXPECT_EQ(db.GetParamSet(a).status, ParamStatus::kDone);
  EXPECT_EQ(*db.GetParamSet(a).run_id, 42);
  EXPECT_EQ(db.GetParamSet(b).status, ParamStatus::kInvalid);
  EXPECT_EQ(db.GetParamSet(b).note, "threshold out of range");
  EXPECT_EQ(db.GetParamSet(c).status, ParamStatus::kRunning);
  EXPECT_EQ(db.ListParamSets("", ParamStatus::kInvalid).size(), 1u);
  // Re-enqueueing an invalid set does not resurrect it.
  EXPECT_EQ(db.Enqueue("linemod", R"({"threshold": 80})"), b);
  EXPECT_EQ(db.GetParamSet(b).status, ParamStatus::kInvalid);
  EXPECT_THROW(db.MarkDone(999), ExperimentDbError);
  EXPECT_THROW(db.GetParamSet(999), ExperimentDbError);
}

TEST(ExperimentDb, TwoProcessesWriteAndClaim) {
  const fs::path dir = TempDir("concurrent");
  const fs::path db_path = dir / "exp.sqlite";
  const fs::path run = MakeRunFolder(dir / "run");
  constexpr int kRunsEach = 15;
  constexpr int kSets = 40;
  {
    ExperimentDb db = ExperimentDb::Open(db_path);
    for (int i = 0; i < kSets; ++i) db.Enqueue("ppf", "{\"i\": " + std::to_string(i) + "}");
  }
  // Each process records runs and claims parameter sets until the queue is empty; the
  // claimed ids go to a file per process.
  auto work = [&](const std::string& tag) {
    ExperimentDb db = ExperimentDb::Open(db_path);
    std::ofstream claimed(dir / ("claimed_" + tag));
    for (int i = 0; i < kRunsEach; ++i) {
      RecordRun(db_path, run);
      if (std::optional<ParamSet> p = db.ClaimNext("ppf")) {
        claimed << p->id << "\n";
        db.MarkDone(p->id);
      }
    }
    while (std::optional<ParamSet> p = db.ClaimNext("ppf")) {
      claimed << p->id << "\n";
      db.MarkDone(p->id);
    }
  };
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    int rc = 0;
    try {
      work("child");
    } catch (const std::exception& e) {
      std::fprintf(stderr, "child: %s\n", e.what());
      rc = 1;
    }
    _exit(rc);
  }
  work("parent");
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);

  ExperimentDb db = ExperimentDb::Open(db_path);
  const std::vector<RunRow> runs = db.ListRuns();
  EXPECT_EQ(runs.size(), 2u * kRunsEach);
  for (const RunRow& r : runs) EXPECT_EQ(db.ImageResults(r.id).size(), 3u);
  std::multiset<std::int64_t> ids;
  int from_child = 0;
  for (const char* tag : {"parent", "child"}) {
    std::ifstream in(dir / (std::string("claimed_") + tag));
    std::int64_t id;
    while (in >> id) {
      ids.insert(id);
      if (std::string(tag) == "child") ++from_child;
    }
  }
  EXPECT_EQ(ids.size(), static_cast<std::size_t>(kSets));
  EXPECT_EQ(std::set<std::int64_t>(ids.begin(), ids.end()).size(), static_cast<std::size_t>(kSets))
      << "a parameter set was claimed twice";
  EXPECT_EQ(db.ListParamSets("ppf", ParamStatus::kDone).size(), static_cast<std::size_t>(kSets));
  std::printf("child claimed %d of %d\n", from_child, kSets);
}

TEST(ExperimentDb, Sha1AndCanonicalJson) {
  EXPECT_EQ(Sha1Hex(""), "da39a3ee5e6b4b0d3255bfef95601890afd80709");
  EXPECT_EQ(Sha1Hex("abc"), "a9993e364706816aba3e25717850c26c9cd0d89d");
  EXPECT_EQ(Sha1Hex(std::string(1000000, 'a')), "34aa973cd4c4daa4f61eeb2bdbad27316534016f");
  EXPECT_EQ(CanonicalJson(R"({"b": [1, 2.5], "a": {"y": true, "x": null}})"),
            R"({"a":{"x":null,"y":true},"b":[1,2.5]})");
}

}  // namespace
}  // namespace testbed
