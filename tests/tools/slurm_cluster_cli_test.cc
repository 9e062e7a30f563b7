// tools/cluster/ on a real one-node Slurm 22.05 cluster from Debian's packages (slurm-wlm,
// munge), brought up by tools/cluster/slurm_local_cluster.sh in a temp folder (generated
// slurm.conf with this node's CPUs and memory; munged, slurmctld, slurmd): submit_slurm.sh
// submits slurm_generate.sbatch as an 8-task array with the merge as a dependent job;
// one task is scancelled while it runs; the merge (afterany) then fails naming that shard;
// the same command again submits only that shard and merges; the merged dataset equals
// the unsharded run byte for byte (diff -r, the generate_*_of_*.json timing summaries
// aside). Logs go beside the output, never into the submit folder; a task larger than
// every node is refused up front. Skipped, saying why, only where Slurm is not installed
// or cannot be started (not root).
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>
#include "tests/cli_test_util.h"
#include "tests/test_paths.h"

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

}  // namespace

TEST(SlurmCluster, CancelledTaskResubmittedMergeEqualsUnshardedRun) {
  if (Shell("command -v slurmctld || test -x /usr/sbin/slurmctld").code != 0) {
    GTEST_SKIP() << "Slurm not installed (apt-get install slurm-wlm munge; tools/install_deps.sh)";
  }
  if (geteuid() != 0) GTEST_SKIP() << "a local Slurm cluster needs root (slurmd starts jobs as their user)";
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
    return slurm.Run("cd " + (root / "submit").string() + " && bash " + kCluster + "submit_slurm.sh --shards 8 --out " +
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
  EXPECT_NE(mlog.out.find("shard(s) " + shard + " of 8 did not finish"), std::string::npos) << mlog.out;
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
