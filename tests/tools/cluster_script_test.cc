// tools/cluster/: parallel_generate.sh (GNU parallel or xargs -P) and slurm_generate.sbatch
// (run here as plain bash with the SLURM_ARRAY_* variables an array task gets) produce,
// after their merge, the same dataset as one unsharded `testbed generate` (diff -r, except
// the generate_*_of_*.json timing summaries); rerunning is a no-op. Skipped without bash.
#include <gtest/gtest.h>

#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <string>
#include "tests/cli_test_util.h"
#include "tests/test_paths.h"
#include "tests/test_util.h"

namespace fs = std::filesystem;
using testbed::test::ReadFile;
using testbed::test::TempDir;

namespace {

using cli_test::Result;
using cli_test::Shell;

bool HaveBash() { return Shell("command -v bash").code == 0; }
bool HaveParallel() { return Shell("command -v parallel").code == 0; }

const std::string kTestbed = std::string(TESTBED_BIN_DIR) + "/testbed";
const std::string kCluster = std::string(TESTBED_SOURCE_DIR) + "/tools/cluster/";
const std::string kRun = "--preset tiny_test --scenes 5 --seed 11";

// The unsharded reference run.
void Reference(const fs::path& out) {
  const Result r = Shell(kTestbed + " generate " + kRun + " --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.out;
}

void ExpectSameDataset(const fs::path& a, const fs::path& b) {
  ASSERT_TRUE(fs::exists(b / "test" / "000004" / "scene_gt.json")) << b;
  const Result d = Shell("diff -r -x 'generate_*.json' " + a.string() + " " + b.string());
  EXPECT_EQ(d.code, 0) << d.out;
}

}  // namespace

TEST(ClusterScripts, ParallelGenerateMatchesUnshardedRun) {
  if (!HaveBash()) GTEST_SKIP() << "bash missing";
  const fs::path d = TempDir("parallel");
  Reference(d / "full");
  std::vector<std::string> engines = {"xargs"};
  if (HaveParallel()) engines.push_back("parallel");
  for (const std::string& engine : engines) {
    SCOPED_TRACE(engine);
    const fs::path out = d / ("merged_" + engine);
    const std::string cmd = "bash " + kCluster + "parallel_generate.sh --shards 2 --engine " + engine +
                            " --testbed " + kTestbed + " --out " + out.string() + " -- " + kRun;
    const Result r = Shell(cmd);
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_TRUE(fs::exists(out.string() + ".shards/shard_1_of_2.log")) << r.out;
    ExpectSameDataset(d / "full", out);
    // A rerun (what you do after a kill) skips every finished scene; the merge is a no-op.
    const Result again = Shell(cmd);
    ASSERT_EQ(again.code, 0) << again.out;
    EXPECT_NE(again.out.find("0 scenes written"), std::string::npos) << again.out;
    EXPECT_NE(again.out.find("0 scenes copied"), std::string::npos) << again.out;
    ExpectSameDataset(d / "full", out);
  }
  // Usage errors: exit 2, one message, nothing generated.
  const Result bad = Shell("bash " + kCluster + "parallel_generate.sh --shards 2 --out " +
                           (d / "bad").string() + " -- " + kRun + " --shard 0/2");
  EXPECT_EQ(bad.code, 2) << bad.out;
  EXPECT_FALSE(fs::exists(d / "bad.shards"));
  EXPECT_EQ(Shell("bash " + kCluster + "parallel_generate.sh --help").code, 0);
  fs::remove_all(d);
}

TEST(ClusterScripts, SlurmArrayTasksAndMergeMatchUnshardedRun) {
  if (!HaveBash()) GTEST_SKIP() << "bash missing";
  const fs::path d = TempDir("slurm");
  Reference(d / "full");
  const std::string env = "PRESET=tiny_test SCENES=5 SEED=11 OUT=" + (d / "merged").string() +
                          " TESTBED=" + kTestbed + " ";
  const std::string script = "bash " + kCluster + "slurm_generate.sbatch";
  // The merge refuses to run before every shard has finished.
  for (int i = 0; i < 3; ++i) {
    const Result r = Shell(env + "SLURM_ARRAY_TASK_ID=" + std::to_string(i) +
                           " SLURM_ARRAY_TASK_COUNT=3 SLURM_ARRAY_TASK_MIN=0 SLURM_ARRAY_TASK_MAX=2 " +
                           script);
    ASSERT_EQ(r.code, 0) << r.out;
    if (i == 0) {
      const Result early = Shell(env + "MODE=merge " + script);
      EXPECT_EQ(early.code, 2) << early.out;
      EXPECT_NE(early.out.find("did not finish"), std::string::npos) << early.out;
    }
  }
  const Result m = Shell(env + "MODE=merge " + script);
  ASSERT_EQ(m.code, 0) << m.out;
  ExpectSameDataset(d / "full", d / "merged");
  // A non-contiguous array cannot map task ids to shards.
  const Result bad = Shell(env + "SLURM_ARRAY_TASK_ID=1 SLURM_ARRAY_TASK_COUNT=2 "
                                 "SLURM_ARRAY_TASK_MIN=1 SLURM_ARRAY_TASK_MAX=2 " + script);
  EXPECT_EQ(bad.code, 2) << bad.out;
  fs::remove_all(d);
}
