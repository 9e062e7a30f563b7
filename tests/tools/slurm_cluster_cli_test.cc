// tools/cluster/ on a real one-node Slurm 22.05 cluster from Debian's packages (slurm-wlm,
// munge), brought up by tools/cluster/slurm_local_cluster.sh in a temp folder (generated
// slurm.conf with this node's CPUs and memory; munged, slurmctld, slurmd): submit_slurm.sh
// submits slurm_generate.sbatch as a 4-task array with the merge as a dependent job;
// one task is scancelled while it runs; the merge (afterany) then fails naming that shard;
// the same command again submits only that shard and merges; the merged dataset equals
// the unsharded run byte for byte (diff -r, the generate_*_of_*.json timing summaries
// aside). Logs go beside the output, never into the submit folder; a task larger than
// every node is refused up front. Skipped, saying why, only where Slurm is not installed
// or cannot be started (not root). And an optimiser study as a Slurm array of workers
// (slurm_optimize.sbatch) on a real PostgreSQL server (PgTestServer): one task scancelled
// while it holds a set; every set still runs to completion exactly once. And a sweep as a
// Slurm array (slurm_sweep.sbatch) with one shard task scancelled: the finish job's table
// equals the unsharded sweep's.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>
#include "eval/experiment_db.h"
#include "tests/cli_test_util.h"
#include "tests/test_paths.h"
#include "tests/tools/pg_test_server.h"

namespace fs = std::filesystem;
using cli_test::Result;
using cli_test::Shell;

namespace {

const std::string kTestbed = std::string(TESTBED_BIN_DIR) + "/testbed";
const std::string kCluster = std::string(TESTBED_SOURCE_DIR) + "/tools/cluster/";

// The one-node cluster of slurm_local_cluster.sh; stopped when the object goes.
class LocalSlurm {
 public:
  explicit LocalSlurm(const fs::path& dir) : dir_(dir) {
    start_ = Shell("bash " + kCluster + "slurm_local_cluster.sh start " + dir_.string());
  }
  ~LocalSlurm() { Stop(); }
  // Stops the daemons (by the pid files in the folder: call it before removing that).
  void Stop() { Shell("bash " + kCluster + "slurm_local_cluster.sh stop " + dir_.string()); }
  // 0 up, 3 not installed / not root, else failed to start.
  int Code() const { return start_.code; }
  const std::string& Out() const { return start_.out; }
  // `cmd` with this cluster's SLURM_CONF.
  Result Run(const std::string& cmd) const {
    return Shell("export SLURM_CONF=" + (dir_ / "slurm.conf").string() + "; " + cmd);
  }

 private:
  fs::path dir_;
  Result start_;
};

nlohmann::json LastJson(const std::string& out) {
  std::istringstream ss(out);
  std::string line, last;
  while (std::getline(ss, line)) {
    if (!line.empty() && line[0] == '{') last = line;
  }
  return last.empty() ? nlohmann::json() : nlohmann::json::parse(last);
}

// JobState of a job (or array task "J_I") as scontrol shows it; "" when unknown.
std::string JobState(const LocalSlurm& s, const std::string& id) {
  const Result r = s.Run("scontrol show job -o " + id + " | sed -n 's/.*JobState=\\([A-Z_]*\\).*/\\1/p'");
  std::string st = r.out;
  while (!st.empty() && (st.back() == '\n' || st.back() == ' ')) st.pop_back();
  return st;
}

// Waits (up to timeout_s) until squeue lists nothing for `id`.
bool WaitGone(const LocalSlurm& s, const std::string& id, double timeout_s) {
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < timeout_s) {
    if (s.Run("squeue -h -j " + id + " -o %i").out.empty()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  return false;
}

// Why a local cluster cannot be brought up here ("" when it can be tried).
std::string WhyNoLocalSlurm() {
  if (Shell("command -v slurmctld || test -x /usr/sbin/slurmctld").code != 0) {
    return "Slurm not installed (apt-get install slurm-wlm munge; tools/install_deps.sh)";
  }
  if (geteuid() != 0) return "a local Slurm cluster needs root (slurmd starts jobs as their user)";
  return "";
}

}  // namespace

TEST(SlurmCluster, CancelledTaskResubmittedMergeEqualsUnshardedRun) {
  if (const std::string why = WhyNoLocalSlurm(); !why.empty()) GTEST_SKIP() << why;
  const fs::path root = cli_test::MakeTempRoot("testbed_slurm");
  LocalSlurm slurm(root / "cluster");
  if (slurm.Code() == 3) GTEST_SKIP() << slurm.Out();
  ASSERT_EQ(slurm.Code(), 0) << slurm.Out();

  const std::string run = "--preset tiny_test --scenes 8 --seed 11";
  Result r = Shell(kTestbed + " generate " + run + " --threads 2 --out " + (root / "full").string());
  ASSERT_EQ(r.code, 0) << r.out;

  // A task larger than every node is refused before anything is submitted.
  r = slurm.Run("bash " + kCluster + "submit_slurm.sh --shards 8 --cpus-per-task 4096 --out " +
                (root / "big").string() + " --testbed " + kTestbed + " -- " + run);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("PartitionConfig"), std::string::npos) << r.out;

  // Submitted from a folder of its own: no log may land there.
  fs::create_directories(root / "submit");
  const auto submit = [&](const std::string& flags) {
    return slurm.Run("cd " + (root / "submit").string() + " && bash " + kCluster + "submit_slurm.sh --shards 4 --out " +
                     (root / "merged").string() + " --testbed " + kTestbed + flags + " -- " + run);
  };
  r = submit("");
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json first = LastJson(r.out);
  const std::string array = first.value("array_job", ""), merge = first.value("merge_job", "");
  ASSERT_FALSE(array.empty()) << r.out;
  const int node_cpus = std::stoi(slurm.Run("sinfo -h -o %c").out);
  EXPECT_GE(first.value("cpus_per_task", 0), 1);
  EXPECT_LE(first.value("cpus_per_task", 0), node_cpus);  // sized from the cluster: never PENDING forever

  // The first task seen running is cancelled mid-run.
  std::string task;
  const auto t0 = std::chrono::steady_clock::now();
  while (task.empty() && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {
    const Result q = slurm.Run("squeue -h -r -j " + array + " -t R -o %i | head -1");
    if (!q.out.empty() && q.out != "\n") task = q.out.substr(0, q.out.find('\n'));
    if (task.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_FALSE(task.empty()) << "no task of array " << array << " started";
  ASSERT_EQ(slurm.Run("scancel " + task).code, 0);
  const std::string shard = task.substr(task.find('_') + 1);
  ASSERT_TRUE(WaitGone(slurm, merge, 120)) << "the merge job never ended";
  EXPECT_EQ(JobState(slurm, task), "CANCELLED");
  EXPECT_EQ(JobState(slurm, merge), "FAILED");  // afterany: it ran, found the shard missing
  const fs::path logs = root / "merged.shards" / "logs";
  const Result mlog = Shell("cat " + (logs / ("merge_" + merge + ".log")).string());
  EXPECT_NE(mlog.out.find("shard(s) " + shard + " of 4 did not finish"), std::string::npos) << mlog.out;
  EXPECT_TRUE(fs::exists(logs / ("generate_" + array + "_" + shard + ".log")));
  EXPECT_TRUE(fs::is_empty(root / "submit"));

  // The same command again: only the cancelled shard, then the merge.
  const auto t1 = std::chrono::steady_clock::now();
  r = submit(" --wait");
  ASSERT_EQ(r.code, 0) << r.out << Shell("cat " + logs.string() + "/*.log").out;
  EXPECT_EQ(LastJson(r.out).value("tasks", ""), shard) << r.out;
  std::printf("resubmit of 1 shard + merge: %.1f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count());
  const Result d = Shell("diff -r -x 'generate_*.json' " + (root / "full").string() + " " + (root / "merged").string());
  EXPECT_EQ(d.code, 0) << d.out;
  EXPECT_TRUE(fs::exists(root / "merged" / "test" / "000007" / "scene_gt.json"));
  EXPECT_TRUE(fs::is_empty(root / "submit"));
  const std::string ctld_pid = Shell("cat " + (root / "cluster" / "slurmctld.pid").string()).out;
  slurm.Stop();
  // Gone, or a zombie waiting to be reaped.
  EXPECT_NE(Shell("ps -o stat= -p " + ctld_pid + " | grep -qv Z").code, 0) << "slurmctld " << ctld_pid << " runs";
  fs::remove_all(root);
}

TEST(SlurmCluster, OptimiserStudyWorkersOnPostgresCancelledTaskSetRunsOnce) {
  using namespace testbed;
  if (const std::string why = WhyNoLocalSlurm(); !why.empty()) GTEST_SKIP() << why;
  if (!ExperimentDbHasPostgres()) GTEST_SKIP() << "this build has no PostgreSQL backend (libpq)";
  PgTestServer pg;
  if (!pg.Installed()) GTEST_SKIP() << pg.Error();
  ASSERT_TRUE(pg.Start()) << pg.Error();
  const fs::path root = cli_test::MakeTempRoot("testbed_slurm_opt");
  LocalSlurm slurm(root / "cluster");
  if (slurm.Code() == 3) GTEST_SKIP() << slurm.Out();
  ASSERT_EQ(slurm.Code(), 0) << slurm.Out();

  const std::string db = " --db '" + pg.Url() + "'";
  Result r = Shell(kTestbed + " optimize init --study so --preset tiny_test --detector gt-perturbed --scenes 1 --seed 3 "
                              "--score recall --threads 1 --dir " + (root / "so").string() + db);
  ASSERT_EQ(r.code, 0) << r.out;
  r = Shell(kTestbed + " optimize enqueue --study so --grid trans_noise_m=0.001:0.005:0.001" + db);
  ASSERT_EQ(r.code, 0) << r.out;
  const fs::path logs = root / "logs";
  fs::create_directories(logs);
  r = slurm.Run("STUDY=so DB='" + pg.Url() + "' LEASE_S=2 TESTBED=" + kTestbed +
                " sbatch --parsable --export=ALL --array=0-2 --output=" + logs.string() + "/%x_%A_%a.log " + kCluster +
                "slurm_optimize.sbatch");
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string array = r.out.substr(0, r.out.find_first_of(";\n"));

  // The first worker seen holding a set is scancelled (its claim names its array task).
  ExperimentDb watch = ExperimentDb::Open(pg.Url());
  std::optional<ParamSet> victim;
  const auto t0 = std::chrono::steady_clock::now();
  while (!victim && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {
    ParamSetFilter f;
    f.study = "so";
    f.status = ParamStatus::kRunning;
    for (const ParamSet& p : watch.ListParamSets(f)) {
      if (p.worker.rfind("slurm-", 0) == 0) victim = p;
    }
    if (!victim) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(victim) << "no worker task claimed a set";
  const std::string job = victim->worker.substr(6, victim->worker.find('/') - 6);
  const Result cancel = slurm.Run("scancel " + job + " && squeue -h -r -o '%i %A %t'");
  ASSERT_EQ(cancel.code, 0) << cancel.out;
  std::printf("cancelled job %s (claim %s); queue then:\n%s", job.c_str(), victim->worker.c_str(), cancel.out.c_str());
  ASSERT_TRUE(WaitGone(slurm, array, 120)) << "the workers never ended";
  EXPECT_EQ(JobState(slurm, job), "CANCELLED");

  ParamSetFilter f;
  f.study = "so";
  const std::vector<ParamSet> sets = watch.ListParamSets(f);
  ASSERT_EQ(sets.size(), 5u);
  std::map<std::int64_t, int> runs_of_set;
  RunFilter rf;
  rf.kind = RunKind::kOptimize;
  for (const RunRow& run : watch.ListRuns(rf)) {
    if (run.params_id && run.study == "so") ++runs_of_set[*run.params_id];
  }
  for (const ParamSet& p : sets) {
    EXPECT_EQ(p.status, ParamStatus::kDone) << "set " << p.id << Shell("cat " + logs.string() + "/*.log").out;
    EXPECT_EQ(runs_of_set[p.id], 1) << "set " << p.id;
    EXPECT_EQ(p.attempts, p.id == victim->id ? 2 : 1) << "set " << p.id;
    EXPECT_NE(p.worker.rfind("slurm-" + job + "/", 0), 0u) << "set " << p.id << " finished by the cancelled task";
  }
  slurm.Stop();
  if (!HasFailure()) fs::remove_all(root);
}

namespace {

// Everything of a sweep.json that is a function of the inputs and seed: per point its knobs,
// measured statistics, non-timing scores and recall interval; the breaking points.
nlohmann::json SweepOutcome(const fs::path& sweep_json) {
  const nlohmann::json s = cli_test::ReadJson(sweep_json);
  nlohmann::json out = {{"complete", s.at("complete")}, {"breaking_points", s.at("breaking_points")},
                        {"points", nlohmann::json::array()}};
  for (const nlohmann::json& p : s.at("points")) {
    nlohmann::json scores = nlohmann::json::object();
    for (auto it = p.at("scores").begin(); it != p.at("scores").end(); ++it) {
      const std::string& k = it.key();
      const bool timing = k.find("time") != std::string::npos || k.find("fps") != std::string::npos ||
                          (k.size() > 2 && k.compare(k.size() - 2, 2, "_s") == 0) ||
                          (k.size() > 3 && k.compare(k.size() - 3, 3, "_ms") == 0);
      if (!timing) scores[k] = it.value();
    }
    out["points"].push_back({{"point", p.at("point")}, {"knobs", p.at("knobs")}, {"measured", p.at("measured")},
                             {"scores", scores}, {"ci", p.at("ci")}});
  }
  return out;
}

}  // namespace

// A sweep as a Slurm array (slurm_sweep.sbatch): two shard tasks, one scancelled as soon as
// it is seen, then the finish job (afterany) computes that shard's points; the table equals
// the unsharded sweep's.
TEST(SlurmCluster, SweepShardsWithCancelledTaskEqualUnshardedSweep) {
  if (const std::string why = WhyNoLocalSlurm(); !why.empty()) GTEST_SKIP() << why;
  const fs::path root = cli_test::MakeTempRoot("testbed_slurm_sweep");
  LocalSlurm slurm(root / "cluster");
  if (slurm.Code() == 3) GTEST_SKIP() << slurm.Out();
  ASSERT_EQ(slurm.Code(), 0) << slurm.Out();

  const std::string args = "--preset tiny_test --detector gt-perturbed --vary detector.trans_noise_m=0:0.03:0.01 "
                           "--scenes 2 --seed 5";
  Result r = Shell(kTestbed + " sweep " + args + " --threads 2 --no-report --out " + (root / "full").string() +
                   " --db " + (root / "full.sqlite").string());
  ASSERT_EQ(r.code, 0) << r.out;

  const fs::path logs = root / "sw_logs";
  fs::create_directories(logs);
  const std::string env = "SWEEP_ARGS='" + args + "' OUT=" + (root / "sw").string() + " DB=" +
                          (root / "sw.sqlite").string() + " ALLOW_SQLITE=1 TESTBED=" + kTestbed;
  r = slurm.Run(env + " sbatch --parsable --export=ALL --array=0-1 --output=" + logs.string() + "/%x_%A_%a.log " +
                kCluster + "slurm_sweep.sbatch");
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string array = r.out.substr(0, r.out.find_first_of(";\n"));
  // --array=0: the script's own #SBATCH --array=0-7 would make eight finish jobs.
  r = slurm.Run("MODE=finish " + env + " sbatch --parsable --export=ALL --array=0 --dependency=afterany:" + array +
                " --output=" + logs.string() + "/finish_%A.log " + kCluster + "slurm_sweep.sbatch");
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string finish = r.out.substr(0, r.out.find_first_of(";\n"));
  ASSERT_EQ(slurm.Run("scancel " + array + "_1").code, 0);  // shard 1 of 2: grid points 1 and 3
  ASSERT_TRUE(WaitGone(slurm, array, 120)) << "the shard tasks never ended";
  ASSERT_TRUE(WaitGone(slurm, finish, 120)) << "the finish job never ended";
  const std::string all_logs = Shell("cat " + logs.string() + "/*.log").out;
  EXPECT_EQ(JobState(slurm, finish), "COMPLETED") << all_logs;
  // The finish job computed exactly the cancelled shard's points and kept shard 0's.
  const Result flog = Shell("cat " + logs.string() + "/finish_" + finish + "*.log");
  EXPECT_NE(flog.out.find("4 grid points (2 run now, 2 kept)"), std::string::npos) << all_logs;

  const nlohmann::json full = SweepOutcome(root / "full" / "sweep.json");
  const nlohmann::json sharded = SweepOutcome(root / "sw" / "sweep.json");
  EXPECT_TRUE(sharded.at("complete").get<bool>());
  EXPECT_EQ(sharded.at("points").size(), 4u);
  EXPECT_EQ(sharded, full) << "sharded:\n" << sharded.dump(1) << "\nunsharded:\n" << full.dump(1);
  slurm.Stop();
  if (!HasFailure()) fs::remove_all(root);
}
