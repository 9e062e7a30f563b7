// `testbed merge`: shards of one generate run merged into one folder equal the
// unsharded run byte for byte (except the generate_*.json timing summaries), and
// mismatched inputs are refused with one clear line.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>
#include "tests/cli_test_util.h"
#include "tests/test_util.h"

namespace fs = std::filesystem;
using testbed::test::ReadFile;
using testbed::test::TempDir;

namespace {

using cli_test::Result;
using cli_test::RunTestbed;

std::map<std::string, std::string> Snapshot(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string rel = fs::relative(e.path(), dir).string();
    if (rel.rfind("generate_", 0) == 0) continue;  // wall-clock timing differs
    files[rel] = ReadFile(e.path());
  }
  return files;
}

void ExpectSame(const fs::path& a_dir, const fs::path& b_dir) {
  const auto a = Snapshot(a_dir), b = Snapshot(b_dir);
  ASSERT_GT(a.size(), 10u);
  for (const auto& [name, bytes] : a) {
    ASSERT_TRUE(b.count(name)) << name << " missing in " << b_dir;
    EXPECT_TRUE(bytes == b.at(name)) << name << " differs";
  }
  for (const auto& [name, bytes] : b) EXPECT_TRUE(a.count(name)) << name << " extra in " << b_dir;
}

}  // namespace

TEST(TestbedMerge, ShardsMergeIntoTheUnshardedRun) {
  const fs::path d = TempDir("shards");
  const std::string common = "generate --preset tabletop_basic --scenes 3 --seed 5 --out ";
  ASSERT_EQ(RunTestbed(common + (d / "full").string()).code, 0);
  ASSERT_EQ(RunTestbed(common + (d / "s0").string() + " --shard 0/2").code, 0);
  ASSERT_EQ(RunTestbed(common + (d / "s1").string() + " --shard 1/2").code, 0);
  const Result r = RunTestbed("merge " + (d / "s0").string() + " " + (d / "s1").string() + " --out " +
                              (d / "merged").string());
  ASSERT_EQ(r.code, 0) << r.out;
  ExpectSame(d / "full", d / "merged");
  // Hard links give the same bytes; merging again into the same folder is a no-op.
  ASSERT_EQ(RunTestbed("merge " + (d / "s1").string() + " " + (d / "s0").string() + " --link --out " +
                       (d / "linked").string()).code, 0);
  ExpectSame(d / "full", d / "linked");
  const Result again = RunTestbed("merge " + (d / "s0").string() + " " + (d / "s1").string() +
                                  " --out " + (d / "merged").string());
  ASSERT_EQ(again.code, 0) << again.out;
  EXPECT_NE(again.out.find("0 scenes copied"), std::string::npos) << again.out;
  ExpectSame(d / "full", d / "merged");
  // stats.json counts every scene.
  const nlohmann::json stats = nlohmann::json::parse(ReadFile(d / "merged" / "stats.json"));
  EXPECT_EQ(stats.at("scenes").get<int>(), 3);
  EXPECT_EQ(stats.at("images").get<int>(), 9);
  fs::remove_all(d);
}

TEST(TestbedMerge, RefusesShardsOfDifferentRuns) {
  const fs::path d = TempDir("mismatch");
  ASSERT_EQ(RunTestbed("generate --preset tabletop_basic --scenes 2 --seed 1 --shard 0/2 --out " +
                       (d / "a").string()).code, 0);
  ASSERT_EQ(RunTestbed("generate --preset tabletop_basic --scenes 2 --seed 2 --shard 0/2 --out " +
                       (d / "b").string()).code, 0);
  // Two seeds: refused by their run identities, naming the flag and both values, before
  // OUT is made.
  Result r = RunTestbed("merge " + (d / "a").string() + " " + (d / "b").string() + " --out " +
                        (d / "m").string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--seed 1, this run --seed 2"), std::string::npos) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  EXPECT_FALSE(fs::exists(d / "m"));
  // Not a dataset.
  fs::create_directories(d / "empty");
  r = RunTestbed("merge " + (d / "empty").string() + " --out " + (d / "m2").string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("camera.json"), std::string::npos) << r.out;
  EXPECT_EQ(RunTestbed("merge --help").code, 0);
  fs::remove_all(d);
}

TEST(TestbedMerge, MissingShardsNeedPartialAndOutCarriesTheRunIdentity) {
  const fs::path d = TempDir("missing");
  for (int i = 0; i < 3; i += 2) {
    ASSERT_EQ(RunTestbed("generate --preset tiny_test --scenes 3 --seed 4 --shard " + std::to_string(i) +
                         "/3 --out " + (d / ("s" + std::to_string(i))).string()).code, 0);
  }
  const std::string inputs = (d / "s0").string() + " " + (d / "s2").string();
  Result r = RunTestbed("merge " + inputs + " --out " + (d / "m").string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("1 of 3 scenes of the run missing from the inputs (1)"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(d / "m"));
  ASSERT_EQ(RunTestbed("merge " + inputs + " --partial --out " + (d / "m").string()).code, 0);
  // OUT carries the unsharded run's identity: generate resumes it, writing only scene 1,
  // and the result equals the unsharded run.
  r = RunTestbed("generate --preset tiny_test --scenes 3 --seed 4 --out " + (d / "m").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("1 scenes written, 2 already complete"), std::string::npos) << r.out;
  ASSERT_EQ(RunTestbed("generate --preset tiny_test --scenes 3 --seed 4 --out " + (d / "u").string()).code, 0);
  EXPECT_EQ(ReadFile(d / "m" / "run_identity.json"), ReadFile(d / "u" / "run_identity.json"));
  EXPECT_EQ(ReadFile(d / "m" / "test" / "000001" / "scene_gt.json"),
            ReadFile(d / "u" / "test" / "000001" / "scene_gt.json"));
  // A merge into a folder of another run is refused.
  r = RunTestbed("merge " + (d / "s0").string() + " --partial --out " + (d / "u").string());
  EXPECT_EQ(r.code, 0) << r.out;  // the same run: accepted
  ASSERT_EQ(RunTestbed("generate --preset tiny_test --scenes 3 --seed 5 --shard 0/3 --out " +
                       (d / "t").string()).code, 0);
  r = RunTestbed("merge " + (d / "t").string() + " --partial --out " + (d / "u").string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--seed 4, this run --seed 5"), std::string::npos) << r.out;
  fs::remove_all(d);
}
