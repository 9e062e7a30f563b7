// The experiment database on a real PostgreSQL server (Debian's postgresql, started by
// PgTestServer in a temp folder): the same interface as SQLite (runs, scores and their
// doubles exactly, studies, the queue), leases that expire and requeue, a claim that is
// lost cannot write; and four `testbed optimize work` processes on one study, one of them
// SIGKILLed mid-set: every set ran to completion exactly once, the killed worker's set
// once more after its lease ran out. Skipped only when the postgres binaries are absent
// (or this build has no libpq).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>
#include "eval/experiment_db.h"
#include "tests/cli_test_util.h"
#include "tests/test_paths.h"
#include "tests/tools/pg_test_server.h"

namespace fs = std::filesystem;
using namespace testbed;

namespace {

#define START_PG_OR_SKIP(pg)                                                                      \
  if (!ExperimentDbHasPostgres()) GTEST_SKIP() << "this build has no PostgreSQL backend (libpq)"; \
  if (!(pg).Installed()) GTEST_SKIP() << (pg).Error();                                            \
  ASSERT_TRUE((pg).Start()) << (pg).Error()

RunRecord SmallRun(const std::string& detector, double recall) {
  RunRecord r;
  r.kind = RunKind::kBench;
  r.preset = "tiny_test";
  r.detector = detector;
  r.seed = 7;
  r.scenes = 2;
  r.images = 3;
  r.params_json = R"({"k": 0.1})";
  r.scores_json = nlohmann::json{{"recall", recall}, {"breakdowns", {{"object", {{"3", {{"recall", 0.25}}}}}}}}.dump();
  r.images_results = {{1, 0, 0.5, 2, 0.9, 0.7}, {1, 1, -1, 0, 0, 0}};
  return r;
}

TEST(PgExperimentDb, SameInterfaceAsSqlite) {
  PgTestServer pg;
  START_PG_OR_SKIP(pg);
  ExperimentDb db = ExperimentDb::Open(pg.Url());
  EXPECT_EQ(db.SchemaVersion(), kExperimentDbSchemaVersion);
  const double recall = 0.1 + 0.2;  // 0.30000000000000004: must round-trip exactly
  const std::int64_t a = db.AddRun(SmallRun("ppf", recall));
  const std::int64_t b = db.AddRun(SmallRun("tod", 0.5));
  EXPECT_LT(a, b);
  const RunRow ra = db.GetRun(a);
  EXPECT_EQ(ra.detector, "ppf");
  EXPECT_EQ(ra.seed, std::optional<std::int64_t>(7));
  EXPECT_EQ(ra.scores.at("recall"), recall);
  EXPECT_EQ(ra.scores.at("breakdowns.object.3.recall"), 0.25);
  EXPECT_EQ(ra.params_json, R"({"k":0.1})");
  RunFilter f;
  f.detector = "tod";
  ASSERT_EQ(db.ListRuns(f).size(), 1u);
  EXPECT_EQ(db.ListRuns(f)[0].id, b);
  const std::vector<ImageResultRow> img = db.ImageResults(a);
  ASSERT_EQ(img.size(), 2u);
  EXPECT_EQ(img[0].time_s, 0.5);
  EXPECT_LT(img[1].time_s, 0);  // unknown stays unknown (NULL)
  // The same params of the same detector are one set (both runs of ppf would link to it).
  EXPECT_EQ(db.ListParamSets("ppf").size(), 1u);

  Study st;
  st.name = "s";
  st.detector = "gt-perturbed";
  st.preset = "tiny_test";
  st.scenes = 2;
  st.seed = 3;
  st.objective = "recall";
  st.dataset_dir = "/nonexistent";
  db.CreateStudy(st);
  EXPECT_EQ(db.CreateStudy(st).name, "s");  // rerun: the stored one
  bool inserted = false;
  const std::int64_t s1 = db.Enqueue("gt-perturbed", R"({"x": 1})", "s", &inserted);
  EXPECT_TRUE(inserted);
  EXPECT_EQ(db.Enqueue("gt-perturbed", R"({"x":1})", "s", &inserted), s1);
  EXPECT_FALSE(inserted);
  EXPECT_THROW(db.Enqueue("ppf", "{}", "s"), ExperimentDbError);  // another detector's study
  const ParamSet got = db.GetParamSet(s1);
  EXPECT_EQ(got.status, ParamStatus::kQueued);
  EXPECT_EQ(got.attempts, 0);

  // A server that is not there: one line naming the URL, its password hidden.
  try {
    ExperimentDb::Open("postgresql://u:secret@/nodb?host=/nonexistent_socket_dir");
    ADD_FAILURE() << "no error";
  } catch (const ExperimentDbError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.find("secret"), std::string::npos) << m;
    EXPECT_NE(m.find("u:***@"), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  }
}

TEST(PgExperimentDb, LeaseExpiresAndRequeuesLostClaimCannotWrite) {
  PgTestServer pg;
  START_PG_OR_SKIP(pg);
  ExperimentDb db = ExperimentDb::Open(pg.Url());
  Study st;
  st.name = "lease";
  st.detector = "gt-perturbed";
  st.preset = "tiny_test";
  st.scenes = 1;
  st.objective = "recall";
  st.dataset_dir = "/nonexistent";
  db.CreateStudy(st);
  const std::int64_t s1 = db.Enqueue("gt-perturbed", R"({"a": 1})", "lease");
  const std::int64_t s2 = db.Enqueue("gt-perturbed", R"({"a": 2})", "lease");
  ClaimOptions o;
  o.lease_s = 0.6;
  const std::optional<ParamSet> c1 = db.ClaimNext("", "lease", o);
  ASSERT_TRUE(c1);
  EXPECT_EQ(c1->id, s1);
  EXPECT_EQ(c1->attempts, 1);
  ExperimentDb other = ExperimentDb::Open(pg.Url());  // another worker
  const std::optional<ParamSet> c2 = other.ClaimNext("", "lease", o);
  ASSERT_TRUE(c2);
  EXPECT_EQ(c2->id, s2);
  EXPECT_FALSE(other.ClaimNext("", "lease", o));  // both held
  ASSERT_TRUE(db.SecondsToLeaseEnd("", "lease"));
  EXPECT_TRUE(other.RenewLease(*c2, 30));  // c2's worker is alive; c1's "dies"
  std::this_thread::sleep_for(std::chrono::milliseconds(900));
  const std::optional<ParamSet> again = other.ClaimNext("", "lease", o);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->id, s1);  // requeued by its lease
  EXPECT_EQ(again->attempts, 2);
  EXPECT_NE(again->worker, c1->worker);
  // The first claim comes back: it cannot renew or write; the new one finishes once.
  EXPECT_FALSE(db.RenewLease(*c1, 30));
  RunRecord run = SmallRun("gt-perturbed", 1.0);
  run.params_json.clear();
  EXPECT_FALSE(db.FinishClaim(*c1, run, 1.0));
  const std::optional<std::int64_t> rid = other.FinishClaim(*again, run, 0.75);
  ASSERT_TRUE(rid);
  EXPECT_FALSE(other.FinishClaim(*again, run, 0.75));  // written once
  const ParamSet done = db.GetParamSet(s1);
  EXPECT_EQ(done.status, ParamStatus::kDone);
  EXPECT_EQ(done.run_id, rid);
  EXPECT_EQ(done.objective, std::optional<double>(0.75));
  EXPECT_EQ(db.GetRun(*rid).params_id, std::optional<std::int64_t>(s1));
  RunFilter f;
  f.detector = "gt-perturbed";
  EXPECT_EQ(db.ListRuns(f).size(), 1u);
}

double SecondsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// `testbed ARGS > log 2>&1` in the background; its pid (the shell execs testbed).
pid_t Spawn(const std::string& args, const fs::path& log) {
  const std::string cmd = "exec " + std::string(TESTBED_BIN_DIR) + "/testbed " + args + " > " + log.string() + " 2>&1";
  const pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

// The last line of the file that is a JSON object (stderr's progress bars, '\r'-separated,
// may share the line).
nlohmann::json LastJsonLine(const fs::path& file) {
  std::ifstream in(file);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (char& c : text) {
    if (c == '\r') c = '\n';
  }
  std::istringstream ss(text);
  std::string line;
  nlohmann::json last;
  while (std::getline(ss, line)) {
    if (line.empty() || line[0] != '{') continue;
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (!j.is_discarded()) last = j;
  }
  return last;
}

TEST(PgOptimizeCli, FourWorkersOneKilledMidSetEverySetRunsOnce) {
  const auto t_start = std::chrono::steady_clock::now();
  PgTestServer pg;
  START_PG_OR_SKIP(pg);
  std::printf("server: %.1f s\n", SecondsSince(t_start));
  const fs::path root = cli_test::MakeTempRoot("testbed_pg_optimize");
  const std::string db = " --db '" + pg.Url() + "'";
  cli_test::Result r = cli_test::RunTestbed("optimize init --study pg4 --preset tiny_test --detector gt-perturbed "
                                            "--scenes 1 --seed 3 --score recall --threads 1 --dir " +
                                            (root / "pg4").string() + db);
  ASSERT_EQ(r.code, 0) << r.out;
  r = cli_test::RunTestbed("optimize enqueue --study pg4 --grid trans_noise_m=0.001:0.006:0.001" + db);
  ASSERT_EQ(r.code, 0) << r.out;
  const int n_sets = 6;
  std::printf("server + study + queue: %.1f s\n", SecondsSince(t_start));

  std::vector<pid_t> pids;
  for (int w = 0; w < 4; ++w) {
    pids.push_back(Spawn("optimize work --study pg4 --threads 1 --lease-s 2" + db,
                         root / ("worker" + std::to_string(w) + ".log")));
  }
  // Worker 0 is killed as soon as it holds a set (a set takes ~0.3 s or more here).
  ExperimentDb watch = ExperimentDb::Open(pg.Url());
  const std::string tag = "/" + std::to_string(pids[0]) + "/";
  std::optional<ParamSet> victim;
  const auto t0 = std::chrono::steady_clock::now();
  while (!victim && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(20)) {
    ParamSetFilter f;
    f.study = "pg4";
    f.status = ParamStatus::kRunning;
    for (const ParamSet& p : watch.ListParamSets(f)) {
      if (p.worker.find(tag) != std::string::npos) victim = p;
    }
    if (!victim) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(victim) << "worker 0 never claimed a set";
  ASSERT_EQ(kill(pids[0], SIGKILL), 0);
  int status = 0;
  waitpid(pids[0], &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status));
  const ParamSet at_kill = watch.GetParamSet(victim->id);
  ASSERT_EQ(at_kill.status, ParamStatus::kRunning) << "the kill came after the set finished";
  ASSERT_EQ(at_kill.worker, victim->worker);

  // The other three finish the queue, wait for the dead claim's lease and take it over.
  std::set<std::int64_t> ran_by_workers;
  for (int w = 1; w < 4; ++w) {
    ASSERT_EQ(waitpid(pids[w], &status, 0), pids[w]);
    const fs::path log = root / ("worker" + std::to_string(w) + ".log");
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << cli_test::Shell("cat " + log.string()).out;
    const nlohmann::json summary = LastJsonLine(log);
    ASSERT_TRUE(summary.contains("ran")) << log;
    for (const auto& id : summary["ran"]) {
      EXPECT_TRUE(ran_by_workers.insert(id.get<std::int64_t>()).second) << "set " << id << " ran twice";
    }
  }
  std::printf("workers: %.1f s\n", SecondsSince(t0));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(40));

  ParamSetFilter f;
  f.study = "pg4";
  const std::vector<ParamSet> sets = watch.ListParamSets(f);
  ASSERT_EQ(sets.size(), static_cast<std::size_t>(n_sets));
  RunFilter rf;
  rf.kind = RunKind::kOptimize;
  std::map<std::int64_t, int> runs_of_set;
  for (const RunRow& run : watch.ListRuns(rf)) {
    if (run.params_id && run.study == "pg4") ++runs_of_set[*run.params_id];
  }
  for (const ParamSet& p : sets) {
    EXPECT_EQ(p.status, ParamStatus::kDone) << "set " << p.id;
    EXPECT_TRUE(p.objective) << "set " << p.id;
    EXPECT_EQ(runs_of_set[p.id], 1) << "set " << p.id << " recorded " << runs_of_set[p.id] << " runs";
    EXPECT_TRUE(ran_by_workers.count(p.id)) << "set " << p.id << " not reported by a surviving worker";
    EXPECT_EQ(p.attempts, p.id == victim->id ? 2 : 1) << "set " << p.id;
    EXPECT_EQ(p.worker.find(tag), std::string::npos) << "set " << p.id << " finished by the killed worker";
  }
}

}  // namespace
