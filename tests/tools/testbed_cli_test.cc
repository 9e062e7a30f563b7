// End-to-end tests of the `testbed` command: bad input gives one clear line and a
// non-zero exit, generate is deterministic across thread counts, resumes after an
// interruption, and writes a BOP dataset that reads back.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include <opencv2/core.hpp>

#include "core/random.h"
#include "sim/bop_dataset.h"
#include "tests/cli_test_util.h"
#include "tests/test_paths.h"
#include "tests/test_util.h"

namespace fs = std::filesystem;
using testbed::test::ReadFile;
using testbed::test::TempDir;

namespace {

using cli_test::Result;
using cli_test::RunTestbed;

void WriteFile(const fs::path& p, const std::string& s) { std::ofstream(p) << s; }

// Every regular file below `dir` (relative path -> bytes), skipping the timing summaries.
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

std::string SceneWith(const std::string& camera_width, int obj_id) {
  return R"({"name": "t", "instances": [{"obj_id": )" + std::to_string(obj_id) +
         R"(, "world_from_obj": {"rpy_deg": [0, 0, 0], "t": [0, 0, 0]}}],
  "cameras": [{"name": "c", "intrinsics": {"width": )" + camera_width +
         R"(, "height": 120, "fx": 150, "fy": 150, "cx": 79.5, "cy": 59.5},
  "world_from_cam": {"look_at": {"eye": [0.5, 0.0, 0.5], "target": [0, 0, 0]}}}]})";
}

}  // namespace

TEST(TestbedCli, HelpAndUnknownCommand) {
  EXPECT_EQ(RunTestbed("--help").code, 0);
  for (const char* c : {"models", "render", "generate"}) {
    const Result r = RunTestbed(std::string(c) + " --help");
    EXPECT_EQ(r.code, 0) << c;
    EXPECT_NE(r.out.find("--"), std::string::npos) << c;
  }
  const Result r = RunTestbed("frobnicate");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("frobnicate"), std::string::npos);
}

TEST(TestbedCli, BadInputNamesTheProblem) {
  const fs::path d = TempDir("bad");
  // Missing scene file.
  Result r = RunTestbed("render --scene " + (d / "nope.json").string() + " --out " + (d / "o1").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("nope.json"), std::string::npos) << r.out;
  // Malformed JSON.
  WriteFile(d / "broken.json", "{\"name\": \"x\",\n \"instances\": [ }");
  r = RunTestbed("render --scene " + (d / "broken.json").string() + " --out " + (d / "o2").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("broken.json"), std::string::npos) << r.out;
  // Negative resolution: the JSON path of the field is named.
  WriteFile(d / "neg.json", SceneWith("-160", 1));
  r = RunTestbed("render --scene " + (d / "neg.json").string() + " --out " + (d / "o3").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("width"), std::string::npos) << r.out;
  // Unknown model id.
  WriteFile(d / "unknown.json", SceneWith("160", 9999));
  r = RunTestbed("render --scene " + (d / "unknown.json").string() + " --out " + (d / "o4").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("9999"), std::string::npos) << r.out;
  // Unknown preset and bad flags.
  r = RunTestbed("generate --preset no_such_preset --scenes 1 --out " + (d / "o5").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("no_such_preset"), std::string::npos) << r.out;
  r = RunTestbed("generate --preset tabletop_basic --scenes 1 --shard 3/2 --out " + (d / "o6").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("--shard"), std::string::npos) << r.out;
  // Seeds: a negative or overflowing value is an error, not 2^64 - 1 (issue 19, item 6).
  for (const std::string& seed : {std::string("-1"), std::string("99999999999999999999999"), std::string("1e3")}) {
    r = RunTestbed("generate --preset tiny_test --scenes 1 --seed " + seed + " --out " + (d / "o8").string());
    EXPECT_EQ(r.code, 2) << seed << ": " << r.out;
    EXPECT_NE(r.out.find("--seed"), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(d / "o8")) << seed;
  }
  EXPECT_EQ(RunTestbed("generate --preset tiny_test --scenes 1 --seed 18446744073709551615 --out " +
                       (d / "o9").string()).code, 0);
  r = RunTestbed("generate --preset tabletop_basic --scenes 1 --sensor warp_drive --out " + (d / "o7").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("warp_drive"), std::string::npos) << r.out;
  // Nothing was left looking complete by any of the failed runs.
  for (const char* o : {"o1", "o2", "o3", "o4", "o5", "o6", "o7"})
    EXPECT_FALSE(fs::exists(d / o / "test")) << o;
  // Errors are one line.
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  fs::remove_all(d);
}

TEST(TestbedCli, GenerateIsDeterministicAcrossThreadCounts) {
  const fs::path d = TempDir("det");
  const std::string common = "generate --preset tabletop_basic --scenes 2 --seed 7 --out ";
  ASSERT_EQ(RunTestbed(common + (d / "t1").string() + " --threads 1").code, 0);
  ASSERT_EQ(RunTestbed(common + (d / "t2").string() + " --threads 2").code, 0);
  const auto a = Snapshot(d / "t1"), b = Snapshot(d / "t2");
  ASSERT_GT(a.size(), 10u);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, bytes] : a) {
    ASSERT_TRUE(b.count(name)) << name;
    EXPECT_TRUE(bytes == b.at(name)) << name << " differs between 1 and 2 threads";
  }
  // A different seed gives a different dataset.
  ASSERT_EQ(RunTestbed("generate --preset tabletop_basic --scenes 2 --seed 8 --out " + (d / "t3").string()).code, 0);
  EXPECT_NE(Snapshot(d / "t3").at("test/000000/scene_gt.json"), a.at("test/000000/scene_gt.json"));
  fs::remove_all(d);
}

TEST(TestbedCli, GenerateResumesAndShardsAgree) {
  const fs::path d = TempDir("resume");
  const std::string common = "generate --preset tabletop_basic --scenes 3 --seed 3 --out ";
  ASSERT_EQ(RunTestbed(common + (d / "full").string()).code, 0);
  // Shards 0/2 and 1/2 into one folder give the same dataset as one run.
  ASSERT_EQ(RunTestbed(common + (d / "sharded").string() + " --shard 0/2").code, 0);
  ASSERT_EQ(RunTestbed(common + (d / "sharded").string() + " --shard 1/2").code, 0);
  const auto full = Snapshot(d / "full");
  EXPECT_TRUE(full == Snapshot(d / "sharded"));
  // Simulate a kill in scene 1: its final folder vanishes, a half-written .partial stays.
  const fs::path run = d / "killed";
  ASSERT_EQ(RunTestbed(common + run.string()).code, 0);
  fs::rename(run / "test" / "000001", run / "test" / "000001.partial");
  fs::remove(run / "test" / "000001.partial" / "scene_gt.json");
  {
    testbed::BopReader reader(run);
    EXPECT_EQ(reader.Scenes("test"), (std::vector<int>{0, 2}));
  }
  const Result r = RunTestbed(common + run.string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("1 scenes written, 2 already complete"), std::string::npos) << r.out;
  EXPECT_TRUE(full == Snapshot(run));
  fs::remove_all(d);
}

// A rerun with another identity, or into a folder of the user's files, is refused before
// anything is written (issue 19, item 1 and 9).
TEST(TestbedCli, GenerateRefusesAnotherRunsFolder) {
  const fs::path d = TempDir("identity");
  const fs::path run = d / "run";
  const std::string base = "generate --preset tiny_test --out " + run.string();
  ASSERT_EQ(RunTestbed(base + " --scenes 2 --seed 9").code, 0);
  const auto before = Snapshot(run);
  struct Case {
    std::string flags, expect;
  };
  const std::vector<Case> cases = {
      {" --scenes 2 --seed 10", "--seed 9, this run --seed 10"},
      {" --scenes 3 --seed 9", "--scenes 2, this run --scenes 3"},
      {" --scenes 2 --seed 9 --png-level 5", "--png-level 1, this run --png-level 5"},
      {" --scenes 2 --seed 9 --sensor kinect_v1", "--sensor \"\", this run --sensor kinect_v1"},
  };
  for (const Case& c : cases) {
    const Result r = RunTestbed(base + c.flags);
    EXPECT_EQ(r.code, 2) << c.flags << ": " << r.out;
    EXPECT_NE(r.out.find(c.expect), std::string::npos) << c.flags << ": " << r.out;
    EXPECT_NE(r.out.find("run_identity.json: the folder holds another run"), std::string::npos) << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  }
  Result r = RunTestbed("generate --preset tabletop_basic --scenes 2 --seed 9 --out " + run.string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--preset tiny_test, this run --preset tabletop_basic"), std::string::npos) << r.out;
  EXPECT_TRUE(before == Snapshot(run)) << "a refused rerun changed the folder";
  // The same run resumes; another shard of it may share the folder.
  r = RunTestbed(base + " --scenes 2 --seed 9 --shard 1/2");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("0 scenes written, 1 already complete"), std::string::npos) << r.out;
  // A folder of the user's files is not the tool's: nothing written, nothing deleted.
  const fs::path mine = d / "mine";
  fs::create_directories(mine / "test" / "000000");
  std::ofstream(mine / "notes.txt") << "keep";
  std::ofstream(mine / "test" / "000000" / "scene_gt.txt") << "keep";
  r = RunTestbed("generate --preset tiny_test --scenes 1 --seed 1 --out " + mine.string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("not empty and not made by this tool"), std::string::npos) << r.out;
  EXPECT_EQ(ReadFile(mine / "notes.txt"), "keep");
  EXPECT_EQ(ReadFile(mine / "test" / "000000" / "scene_gt.txt"), "keep");
  EXPECT_FALSE(fs::exists(mine / "camera.json"));
  EXPECT_FALSE(fs::exists(mine / "run_identity.json"));
  // An empty folder is fine.
  fs::create_directories(d / "empty");
  EXPECT_EQ(RunTestbed("generate --preset tiny_test --scenes 1 --seed 1 --out " + (d / "empty").string()).code, 0);
  fs::remove_all(d);
}

// eval: a folder given as --results and a baseline that is not a SCORES.json of the same
// kind of run are one-line errors, not AR 0 or "no score dropped" (issue 19, items 3, 4).
TEST(TestbedCli, EvalRefusesFoldersAndForeignBaselines) {
  const fs::path d = TempDir("evalbad");
  ASSERT_EQ(RunTestbed("generate --preset tiny_test --scenes 1 --seed 2 --out " + (d / "data").string()).code, 0);
  const std::string eval = "eval --dataset " + (d / "data").string() + " --out " + (d / "S.json").string();
  Result r = RunTestbed(eval + " --results " + (d / "data").string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("a folder, expected a file"), std::string::npos) << r.out;
  WriteFile(d / "empty.csv", "");
  for (const std::string& bad : {std::string("{}"), std::string(R"({"recall": "high"})")}) {
    WriteFile(d / "B.json", bad);
    r = RunTestbed(eval + " --results " + (d / "empty.csv").string() + " --baseline " + (d / "B.json").string());
    EXPECT_EQ(r.code, 2) << bad << ": " << r.out;
    EXPECT_NE(r.out.find("B.json: /"), std::string::npos) << bad << ": " << r.out;
  }
  // Its own scores are a valid baseline; they carry the dataset's identity.
  ASSERT_EQ(RunTestbed(eval + " --results " + (d / "empty.csv").string()).code, 0);
  EXPECT_NE(ReadFile(d / "S.json").find("\"dataset_identity\""), std::string::npos);
  fs::copy_file(d / "S.json", d / "B.json", fs::copy_options::overwrite_existing);
  r = RunTestbed(eval + " --results " + (d / "empty.csv").string() + " --baseline " + (d / "B.json").string());
  EXPECT_EQ(r.code, 0) << r.out;
  // Scores of another dataset are refused.
  ASSERT_EQ(RunTestbed("generate --preset tiny_test --scenes 1 --seed 3 --out " + (d / "other").string()).code, 0);
  r = RunTestbed("eval --dataset " + (d / "other").string() + " --out " + (d / "S2.json").string() +
                 " --results " + (d / "empty.csv").string() + " --baseline " + (d / "B.json").string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("/dataset_identity: scores of another dataset"), std::string::npos) << r.out;
  fs::remove_all(d);
}

// A database that cannot take the run fails before the work, and a read-only command does
// not write a schema into an empty file (issue 19, item 11).
TEST(TestbedCli, BenchChecksTheDatabaseFirstAndRunsListWritesNothing) {
  const fs::path d = TempDir("dbfirst");
  WriteFile(d / "corrupt.sqlite", std::string(4096, 'x'));
  Result r = RunTestbed("bench --preset tiny_test --detector gt-perturbed --scenes 1 --out " + (d / "run").string() +
                        " --db " + (d / "corrupt.sqlite").string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("corrupt.sqlite"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(d / "run")) << "the closed loop ran before the database was checked";
  WriteFile(d / "empty.sqlite", "");
  r = RunTestbed("runs list --db " + (d / "empty.sqlite").string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("an empty file, not an experiment database"), std::string::npos) << r.out;
  EXPECT_EQ(fs::file_size(d / "empty.sqlite"), 0u);
  fs::remove_all(d);
}

// detect with the external adapter keeps the program's CSV byte for byte and takes the
// time per image from its time column (issue 19, item 13).
TEST(TestbedCli, DetectExternalKeepsTheProgramsCsvAndItsTimes) {
  const fs::path d = TempDir("extcsv");
  ASSERT_EQ(RunTestbed("generate --preset tiny_test --scenes 1 --seed 2 --out " + (d / "data").string()).code, 0);
  const std::string csv =
      "scene_id,im_id,obj_id,score,R,t,time\n0,0,1,0.5,1 0 0 0 1 0 0 0 1,216.628638 0 500,0.25\n";
  WriteFile(d / "expected.csv", csv);
  WriteFile(d / "p.json", "{\"command\": \"cp " + (d / "expected.csv").string() + " {out_csv}\"}");
  const Result r = RunTestbed("detect --detector external --params " + (d / "p.json").string() + " --dataset " +
                              (d / "data").string() + " --out " + (d / "out.csv").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(ReadFile(d / "out.csv"), csv);
  EXPECT_NE(r.out.find("median 0.2500 s per image"), std::string::npos) << r.out;
  fs::remove_all(d);
}

// render, bench and sweep write only into an empty folder or one the same run made: a
// folder of the user's files and another command's dataset are refused with nothing
// written or deleted (issue 19, item 9).
TEST(TestbedCli, RenderBenchAndSweepWriteOnlyIntoTheirOwnFolders) {
  const fs::path d = TempDir("ownfolders");
  const fs::path mine = d / "mine";
  fs::create_directories(mine / "test" / "000000");
  WriteFile(mine / "notes.txt", "keep");
  WriteFile(mine / "test" / "000000" / "scene_gt.json", "keep");
  ASSERT_EQ(RunTestbed("generate --preset tiny_test --scenes 1 --seed 2 --out " + (d / "data").string()).code, 0);
  const auto mine_before = Snapshot(mine), data_before = Snapshot(d / "data");
  const std::string scene = std::string(TESTBED_SOURCE_DIR) + "/assets/scenes/example_scene.json";
  const std::string bench = "bench --preset tiny_test --detector gt-perturbed --scenes 1 --no-report --no-vsd --db " +
                            (d / "db.sqlite").string() + " --out ";
  const std::string sweep = "sweep --preset tiny_test --detector gt-perturbed --no-vsd --no-report --scenes 1 "
                            "--vary detector.trans_noise_m=0.01 --out ";
  for (const fs::path& dir : {mine, d / "data"}) {
    for (const std::string& cmd : {"render --scene " + scene + " --out ", bench, sweep}) {
      const Result r = RunTestbed(cmd + dir.string());
      EXPECT_EQ(r.code, 2) << cmd << dir << ": " << r.out;
      const bool ours = dir != mine && cmd.rfind("sweep", 0) != 0;  // generate's identity is there
      EXPECT_NE(r.out.find(ours ? "the folder holds another run (the command generate, this run the command"
                                : "not empty and not made by this tool"),
                std::string::npos)
          << cmd << dir << ": " << r.out;
    }
  }
  EXPECT_TRUE(mine_before == Snapshot(mine)) << "a refused command changed the user's folder";
  EXPECT_TRUE(data_before == Snapshot(d / "data")) << "a refused command changed the dataset";
  // The same render again is the same run; another scene into its folder is not.
  ASSERT_EQ(RunTestbed("render --scene " + scene + " --out " + (d / "r").string()).code, 0);
  EXPECT_EQ(RunTestbed("render --scene " + scene + " --out " + (d / "r").string() + " --repeat 2").code, 0);
  WriteFile(d / "scene2.json", ReadFile(scene) + "\n");
  const Result r = RunTestbed("render --scene " + (d / "scene2.json").string() + " --out " + (d / "r").string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--scene "), std::string::npos) << r.out;
  fs::remove_all(d);
}

// bench with the external adapter records the program's per-image times in bench.json,
// as detect and eval read them (issue 19, item 13).
TEST(TestbedCli, BenchExternalRecordsTheProgramsTimes) {
  const fs::path d = TempDir("benchext");
  const std::string csv =
      "scene_id,im_id,obj_id,score,R,t,time\n0,0,1,0.5,1 0 0 0 1 0 0 0 1,0 0 500,0.25\n";
  WriteFile(d / "expected.csv", csv);
  WriteFile(d / "p.json", "{\"command\": \"cp " + (d / "expected.csv").string() + " {out_csv}\"}");
  const Result r = RunTestbed("bench --preset tiny_test --detector external --scenes 1 --no-report --no-vsd --params " +
                              (d / "p.json").string() + " --out " + (d / "run").string());
  ASSERT_EQ(r.code, 0) << r.out;
  const auto bench = cli_test::ReadJson(d / "run" / "bench.json");
  ASSERT_EQ(bench.at("time_per_image_s").size(), 1u) << bench.dump();
  EXPECT_DOUBLE_EQ(bench.at("time_per_image_s").at(0).get<double>(), 0.25);
  EXPECT_EQ(bench.at("image_ids").at(0), nlohmann::json::array({0, 0}));
  fs::remove_all(d);
}

TEST(TestbedCli, RenderWritesReadableDatasetAndTiming) {
  const fs::path d = TempDir("render");
  const Result r = RunTestbed("render --scene " + std::string(TESTBED_SOURCE_DIR) +
                       "/assets/scenes/example_scene.json --out " + (d / "out").string() +
                       " --repeat 3");
  ASSERT_EQ(r.code, 0) << r.out;
  testbed::BopReader reader(d / "out");
  ASSERT_EQ(reader.Scenes("test"), std::vector<int>{0});
  const testbed::BopScene s = reader.LoadScene("test", 0);
  ASSERT_EQ(s.images.size(), 1u);
  EXPECT_EQ(s.images.at(0).gts.size(), 4u);
  const cv::Mat depth = reader.LoadDepth(s, 0);
  EXPECT_GT(cv::countNonZero(depth), depth.total() / 2);
  const std::string summary = ReadFile(d / "out" / "render.json");
  EXPECT_NE(summary.find("\"median\""), std::string::npos);
  EXPECT_NE(summary.find("\"repeat\": 3"), std::string::npos);
  fs::remove_all(d);
}

TEST(TestbedCli, DistractorsAreNotTargets) {
  const fs::path d = TempDir("targets");
  const Result r = RunTestbed("generate --preset tools_textureless --scenes 3 --seed 5 --out " +
                              (d / "ds").string());
  ASSERT_EQ(r.code, 0) << r.out;
  testbed::BopReader reader(d / "ds");
  const auto targets = reader.Targets();
  ASSERT_FALSE(targets.empty());
  int distractor_gts = 0;
  for (int scene_id : reader.Scenes("test"))
    for (const auto& [im_id, image] : reader.LoadScene("test", scene_id).images)
      for (const auto& g : image.gts) distractor_gts += g.obj_id <= 6;  // the preset's distractors
  EXPECT_GT(distractor_gts, 0) << "the preset should place distractors";
  for (const auto& t : targets) EXPECT_GT(t.obj_id, 6) << "distractor listed as a target";
  fs::remove_all(d);
}

// realism render / score, the realism benchmark without Blender: the testbed's own
// 64-spp render stands in for the Cycles reference and its raw renders for Cycles'.
TEST(TestbedCli, RealismRendersTimesAndScoresAgainstAReference) {
  const fs::path d = TempDir("realism");
  const std::string scene = std::string(TESTBED_SOURCE_DIR) + "/assets/scenes/example_scene.json";
  const std::string common = " --scene " + scene + " --resolution-scale 0.125 --label ex --out-dir " +
                             (d / "img").string() + " --threads 2 --runs ";
  Result r = RunTestbed("realism render --spp 1,4 --denoise both" + common + (d / "runs.tsv").string());
  ASSERT_EQ(r.code, 0) << r.out;
  r = RunTestbed("realism render --spp 64 --denoise off --sample-seed 9" + common + (d / "ref.tsv").string());
  ASSERT_EQ(r.code, 0) << r.out;
  std::ifstream runs_in(d / "runs.tsv"), ref_in(d / "ref.tsv");
  std::string line, text;
  int rows = 0;
  while (std::getline(runs_in, line)) {
    ++rows;
    text += line + "\n";
    if (line.find("\ttestbed\t") != std::string::npos) {  // raw rows again, as "cycles"
      const std::size_t at = line.find("\ttestbed\t");
      text += line.substr(0, at) + "\tcycles\t" + line.substr(at + 9) + "\n";
    }
  }
  EXPECT_EQ(rows, 4);
  std::getline(ref_in, line);
  const std::size_t at = line.find("\ttestbed\t");
  ASSERT_NE(at, std::string::npos) << line;
  text += line.substr(0, at) + "\tcycles_ref\t" + line.substr(at + 9) + "\n";
  std::ofstream(d / "all.tsv") << text;
  r = RunTestbed("realism score --target-samples 4 --runs " + (d / "all.tsv").string() + " --out-dir " + (d / "out").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("equal time"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Cycles 4 samples SSIM"), std::string::npos) << r.out;
  EXPECT_GT(fs::file_size(d / "out" / "ssim_vs_seconds.png"), 1000u);
  // scores.tsv: more samples are closer to the reference; SSIM in (0, 1).
  std::ifstream scores(d / "out" / "scores.tsv");
  std::map<std::string, double> ssim;
  std::getline(scores, line);
  while (std::getline(scores, line)) {
    std::stringstream ss(line);
    std::string label, renderer, samples, wall, cpu, psnr, value;
    ss >> label >> renderer >> samples >> wall >> cpu >> psnr >> value;
    ssim[renderer + samples] = std::stod(value);
  }
  ASSERT_EQ(ssim.size(), 6u);
  EXPECT_GT(ssim["testbed4"], ssim["testbed1"]);
  EXPECT_GT(ssim["testbed_dn1"], ssim["testbed1"]);
  for (const auto& [k, v] : ssim) {
    EXPECT_GT(v, 0.2) << k;
    EXPECT_LT(v, 1.0) << k;
  }
  // A table naming a missing reference fails in one line.
  std::ofstream(d / "bad.tsv") << "ex\ttestbed\t1\t0.1\t0.1\t" << (d / "none.png").string() << "\n";
  r = RunTestbed("realism score --runs " + (d / "bad.tsv").string() + " --out-dir " + (d / "out2").string());
  EXPECT_NE(r.code, 0);
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  fs::remove_all(d);
}

// export-scene: the scene `generate` writes as index I, as glTF; one-line errors.
TEST(TestbedCli, ExportSceneWritesTheGeneratedSceneAsGltf) {
  const fs::path d = TempDir("export_scene");
  Result r = RunTestbed("export-scene --preset tiny_test --seed 1 --index 2 --out " + (d / "s.glb").string());
  ASSERT_EQ(r.code, 0) << r.out;
  // Scene I of a run has seed SceneSeed(seed, I), and its name carries it.
  EXPECT_NE(r.out.find("tiny_test_" + std::to_string(testbed::SceneSeed(1, 2))), std::string::npos) << r.out;
  EXPECT_GT(fs::file_size(d / "s.glb"), 1000u);
  r = RunTestbed("export-scene --scene " + std::string(TESTBED_SOURCE_DIR) +
                 "/assets/scenes/example_scene.json --out " + (d / "e.gltf").string() + " --camera 0");
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json g = cli_test::ReadJson(d / "e.gltf");
  EXPECT_EQ(g["cameras"].size(), 1u);
  EXPECT_EQ(g["extensions"]["KHR_lights_punctual"]["lights"].size(), 2u);
  for (const char* bad : {"--out x.glb", "--scene a.json --seed 3 --out x.glb",
                          "--preset tiny_test --out x.obj", "--preset tiny_test --camera 9 --out x.glb"}) {
    r = RunTestbed(std::string("export-scene ") + bad + " --threads 1", "cd " + d.string() + " && ");
    EXPECT_EQ(r.code, 2) << bad;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << bad << ": " << r.out;
  }
  fs::remove_all(d);
}
