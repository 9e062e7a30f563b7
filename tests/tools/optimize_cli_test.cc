// End-to-end tests of `testbed optimize` with the gt-perturbed reference detector on the
// tiny_test preset: invalid sets are marked with their reason and valid ones evaluated on
// the study's one validation set; --search from a noisy set finds less noise (higher
// recall); two workers on one database run each set exactly once; `runs params`, `runs
// list --kind optimize`, the study report (valid Vega-Lite data, rendered by headless
// chromium when installed) and `sweep --params-from-study`; one-line errors.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>
#include "tests/cli_test_util.h"
#include "tests/test_paths.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using cli_test::Result;
using cli_test::ReadJson;
using cli_test::RunTestbed;
using cli_test::Shell;

const fs::path& Root() {
  static const fs::path root = cli_test::MakeTempRoot("testbed_optimize");
  return root;
}

std::string Db(const std::string& name) { return (Root() / (name + ".sqlite")).string(); }


// The last line of `out` that is a JSON object (commands print one after their summary).
json LastJson(const std::string& out) {
  std::istringstream ss(out);
  std::string line, last;
  while (std::getline(ss, line)) {
    if (!line.empty() && line[0] == '{') last = line;
  }
  if (last.empty()) return json();
  return json::parse(last);
}

// A whole-output JSON document (status --json, runs ... --json): from the first '{' / '['.
json JsonDoc(const std::string& out) {
  const auto p = out.find_first_of("{[");
  return p == std::string::npos ? json() : json::parse(out.substr(p));
}

Result Init(const std::string& study, int scenes) {
  return RunTestbed("optimize init --study " + study + " --preset tiny_test --detector gt-perturbed --scenes " +
                    std::to_string(scenes) + " --seed 3 --score recall --dir " + (Root() / study).string() +
                    " --db " + Db(study) + " --threads 2");
}

json Status(const std::string& study) {
  const Result r = RunTestbed("optimize status --study " + study + " --json --db " + Db(study));
  EXPECT_EQ(r.code, 0) << r.out;
  return JsonDoc(r.out);
}

const json* SetWith(const json& sets, const std::string& key, const json& value) {
  for (const json& s : sets) {
    if (s["params_diff"].contains(key) && s["params_diff"][key] == value) return &s;
  }
  return nullptr;
}

TEST(OptimizeCli, InvalidSetsAreMarkedValidOnesEvaluatedOnOneValidationSet) {
  const std::string st = "basic";
  Result r = Init(st, 6);
  ASSERT_EQ(r.code, 0) << r.out;
  const fs::path dataset = Root() / st / "validation" / "dataset";
  ASSERT_TRUE(fs::is_directory(dataset / "test")) << r.out;
  const json study = ReadJson(Root() / st / "study.json");
  EXPECT_EQ(study["study"], st);
  EXPECT_EQ(study["kind"], "optimize_study");
  EXPECT_EQ(study["detector_defaults"]["trans_noise_m"], 0.0);
  // Again with the same spec: the validation set is kept, not regenerated.
  const auto stamp = fs::last_write_time(dataset / "camera.json");
  r = Init(st, 6);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("kept"), std::string::npos) << r.out;
  EXPECT_EQ(fs::last_write_time(dataset / "camera.json"), stamp);

  r = RunTestbed("optimize enqueue --study " + st + " --db " + Db(st) +
                 R"( --params '{"trans_noise_m": 0.005}' --params '{"trans_noise_m": 0.03}')"
                 R"( --params '{"trans_noise_m": -1}' --params '{"rot_noise_deg": "abc"}')");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(LastJson(r.out)["queued"], 4) << r.out;
  // A set already in the study (given with the default filled in) is not queued again.
  r = RunTestbed("optimize enqueue --study " + st + " --db " + Db(st) +
                 R"( --params '{"trans_noise_m": 0.005, "miss_rate": 0}')");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(LastJson(r.out)["queued"], 0) << r.out;
  EXPECT_EQ(LastJson(r.out)["existing"], 1) << r.out;

  r = RunTestbed("optimize work --study " + st + " --db " + Db(st) + " --threads 2");
  ASSERT_EQ(r.code, 0) << r.out;
  const json w = LastJson(r.out);
  EXPECT_EQ(w["ran"].size(), 2u) << r.out;
  EXPECT_EQ(w["invalid"].size(), 2u) << r.out;
  EXPECT_NE(r.out.find("best: set"), std::string::npos) << r.out;

  const json s = Status(st);
  ASSERT_EQ(s["sets"].size(), 4u);
  EXPECT_EQ(s["counts"]["done"], 2);
  EXPECT_EQ(s["counts"]["invalid"], 2);
  const json* range = SetWith(s["sets"], "trans_noise_m", -1);
  const json* type = SetWith(s["sets"], "rot_noise_deg", "abc");
  const json* low = SetWith(s["sets"], "trans_noise_m", 0.005);
  const json* high = SetWith(s["sets"], "trans_noise_m", 0.03);
  ASSERT_TRUE(range && type && low && high) << s.dump(2);
  EXPECT_EQ((*range)["status"], "invalid");
  EXPECT_NE((*range)["note"].get<std::string>().find("'trans_noise_m'"), std::string::npos) << *range;
  EXPECT_NE((*range)["note"].get<std::string>().find("[0, 10]"), std::string::npos) << *range;
  EXPECT_EQ((*type)["status"], "invalid");
  EXPECT_NE((*type)["note"].get<std::string>().find("'rot_noise_deg'"), std::string::npos) << *type;
  for (const json* d : {low, high}) {
    EXPECT_EQ((*d)["status"], "done");
    ASSERT_TRUE((*d)["objective"].is_number()) << *d;
    ASSERT_TRUE((*d)["run_id"].is_number()) << *d;
  }
  // Less translation noise: more poses within the recall threshold; best first.
  EXPECT_GT((*low)["objective"].get<double>(), (*high)["objective"].get<double>());
  EXPECT_EQ(s["sets"][0]["id"], (*low)["id"]);

  // The runs: kind optimize, linked to their set, evaluated on the study's dataset (no copy).
  r = RunTestbed("runs list --kind optimize --json --db " + Db(st));
  ASSERT_EQ(r.code, 0) << r.out;
  const json runs = JsonDoc(r.out);
  ASSERT_EQ(runs.size(), 2u) << r.out;
  for (const json& run : runs) {
    EXPECT_EQ(run["kind"], "optimize");
    EXPECT_EQ(run["study"], st);
    const fs::path dir = run["run_dir"].get<std::string>();
    EXPECT_TRUE(fs::exists(dir / "SCORES.json")) << dir;
    EXPECT_FALSE(fs::exists(dir / "dataset")) << dir;
    const json bench = ReadJson(dir / "bench.json");
    EXPECT_EQ(fs::path(bench["dataset"].get<std::string>()).lexically_normal(), dataset.lexically_normal());
    EXPECT_EQ(bench["optimize"]["param_set"], run["params_id"]);
  }
  r = RunTestbed("runs show " + std::to_string((*low)["run_id"].get<long long>()) + " --db " + Db(st));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("optimize"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(st), std::string::npos) << r.out;

  r = RunTestbed("runs params --study " + st + " --db " + Db(st));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("must be in [0, 10]"), std::string::npos) << r.out;
  r = RunTestbed("runs params --status invalid --json --db " + Db(st));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(JsonDoc(r.out).size(), 2u) << r.out;
}

TEST(OptimizeCli, SearchFromANoisySetImprovesTheObjective) {
  const std::string st = "search";
  Result r = Init(st, 6);
  ASSERT_EQ(r.code, 0) << r.out;
  r = RunTestbed("optimize enqueue --study " + st + " --db " + Db(st) + R"( --params '{"trans_noise_m": 0.02}')");
  ASSERT_EQ(r.code, 0) << r.out;
  r = RunTestbed("optimize work --study " + st + " --search --top 1 --max 6 --db " + Db(st) + " --threads 2");
  ASSERT_EQ(r.code, 0) << r.out;
  const json w = LastJson(r.out);
  EXPECT_EQ(w["ran"].size(), 6u) << r.out;
  EXPECT_GE(w["searches"].get<int>(), 2) << r.out;

  const json s = Status(st);
  const json* start = SetWith(s["sets"], "trans_noise_m", 0.02);
  ASSERT_TRUE(start) << s.dump(2);
  const double start_objective = (*start)["objective"].get<double>();
  const double best = w["best"]["objective"].get<double>();
  const double best_noise = w["best"]["params"]["trans_noise_m"].get<double>();
  EXPECT_GT(best, start_objective + 0.1) << r.out;
  EXPECT_LT(best_noise, 0.02 * 0.85 * 0.85 + 1e-12) << r.out;  // at least two steps down
  EXPECT_EQ(s["sets"][0]["id"], w["best"]["id"]);
  // The neighbours change one parameter at a time by +-15 % (gt-perturbed's other
  // parameters are 0, which has no relative neighbour; its seed is frozen).
  EXPECT_TRUE(SetWith(s["sets"], "trans_noise_m", 0.017)) << s.dump(2);
  EXPECT_TRUE(SetWith(s["sets"], "trans_noise_m", 0.023)) << s.dump(2);
  for (const json& set : s["sets"]) {
    EXPECT_EQ(set["params_diff"].size(), 1u) << set;
    EXPECT_TRUE(set["params_diff"].contains("trans_noise_m")) << set;
  }
}

TEST(OptimizeCli, SearchStepsIntegersAndStopsWhenNothingIsNew) {
  // gt-perturbed's seed (an integer, frozen unless named) stands in for an integer knob.
  const std::string st = "ints";
  Result r = Init(st, 1);
  ASSERT_EQ(r.code, 0) << r.out;
  r = RunTestbed("optimize enqueue --study " + st + " --db " + Db(st) + R"( --params '{"seed": 20}')");
  ASSERT_EQ(r.code, 0) << r.out;
  r = RunTestbed("optimize work --study " + st + " --search --search-keys seed --top 1 --max 5 --db " + Db(st));
  ASSERT_EQ(r.code, 0) << r.out;
  json s = Status(st);
  std::set<long long> seeds;
  for (const json& set : s["sets"]) {
    EXPECT_EQ(set["params_diff"].size(), 1u) << set;
    seeds.insert(set["params"]["seed"].get<long long>());
  }
  // 20 and its neighbours: 20 - 1, 20 + 1, round(20 / 1.5), round(20 * 1.5).
  EXPECT_EQ(seeds, (std::set<long long>{13, 19, 20, 21, 30})) << s.dump(2);
  EXPECT_EQ(s["counts"]["done"], 5);

  // When no done set has a new neighbour (the one searched parameter is a real at 0,
  // which has no relative neighbour), the search stops on its own (no --max).
  r = RunTestbed("optimize enqueue --study " + st + " --db " + Db(st) + R"( --params '{"miss_rate": 1}')");
  ASSERT_EQ(r.code, 0) << r.out;
  r = RunTestbed("optimize work --study " + st + " --search --search-keys rot_noise_deg --db " + Db(st));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(LastJson(r.out)["ran"].size(), 1u) << r.out;
  EXPECT_EQ(LastJson(r.out)["searches"], 0) << r.out;  // rot_noise_deg is 0 everywhere: nothing new
}

TEST(OptimizeCli, TwoConcurrentWorkersRunEachSetExactlyOnce) {
  const std::string st = "concurrent";
  Result r = Init(st, 3);
  ASSERT_EQ(r.code, 0) << r.out;
  r = RunTestbed("optimize enqueue --study " + st + " --grid trans_noise_m=0:0.014:0.002 --db " + Db(st));
  ASSERT_EQ(r.code, 0) << r.out;
  ASSERT_EQ(LastJson(r.out)["queued"], 8) << r.out;
  const std::string work = std::string(TESTBED_BIN_DIR) + "/testbed optimize work --study " + st + " --db " +
                           Db(st) + " --threads 1";
  const fs::path log1 = Root() / "worker1.log", log2 = Root() / "worker2.log";
  r = Shell("(" + work + " > " + log1.string() + " 2>&1 & " + work + " > " + log2.string() + " 2>&1 & wait)");
  ASSERT_EQ(r.code, 0) << r.out;
  std::multiset<long long> ran;
  for (const fs::path& log : {log1, log2}) {
    std::ifstream in(log);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const json w = LastJson(text);
    ASSERT_TRUE(w.contains("ran")) << text;
    EXPECT_GE(w["ran"].size(), 1u) << "one worker ran nothing: " << text;  // both started at once
    for (const json& id : w["ran"]) ran.insert(id.get<long long>());
  }
  EXPECT_EQ(ran.size(), 8u);
  EXPECT_EQ(std::set<long long>(ran.begin(), ran.end()).size(), 8u) << "a set ran twice";
  const json s = Status(st);
  EXPECT_EQ(s["counts"]["done"], 8) << s.dump(2);
  r = RunTestbed("runs list --kind optimize --json --db " + Db(st));
  ASSERT_EQ(r.code, 0) << r.out;
  const json runs = JsonDoc(r.out);
  std::set<long long> linked;
  for (const json& run : runs) linked.insert(run["params_id"].get<long long>());
  EXPECT_EQ(runs.size(), 8u);
  EXPECT_EQ(linked.size(), 8u);
}

std::string SpecText(const std::string& html, const std::string& id) {
  const std::string open = "<script type=\"application/json\" id=\"spec-" + id + "\">";
  const auto a = html.find(open);
  if (a == std::string::npos) return "";
  const auto b = html.find("</script>", a);
  return html.substr(a + open.size(), b - a - open.size());
}

TEST(OptimizeCli, ReportDrawsTheStudyAndSweepStartsFromItsBest) {
  const std::string st = "report";
  Result r = Init(st, 3);
  ASSERT_EQ(r.code, 0) << r.out;
  r = RunTestbed("optimize enqueue --study " + st + " --grid trans_noise_m=0.004,0.02,0.01 --db " + Db(st) +
                 R"( --params '{"miss_rate": 2}' --params '{}')");
  ASSERT_EQ(r.code, 0) << r.out;
  r = RunTestbed("optimize work --study " + st + " --db " + Db(st));
  ASSERT_EQ(r.code, 0) << r.out;
  r = RunTestbed("report " + (Root() / st).string());
  ASSERT_EQ(r.code, 0) << r.out;
  const json summary = LastJson(r.out);
  ASSERT_GE(summary["plots"].size(), 2u) << r.out;
  EXPECT_EQ(summary["plots"][0], "optimize_experiments");
  EXPECT_EQ(summary["plots"][1], "optimize_histogram");
  const fs::path index = summary["index_html"].get<std::string>();
  std::ifstream in(index);
  const std::string html((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(html.find("data-kind=\"optimize\""), std::string::npos);
  EXPECT_NE(html.find("id=\"invalid-sets\""), std::string::npos);
  EXPECT_NE(html.find("must be in [0, 1]"), std::string::npos);  // miss_rate 2: the reason
  // The charts' data: one point per done experiment, the running best never worse.
  const json a = json::parse(SpecText(html, "optimize_experiments"));
  const json& values = a["data"]["values"];
  ASSERT_EQ(values.size(), 3u) << a.dump(2);
  double best = -1;
  for (const json& v : values) {
    EXPECT_GE(v["best"].get<double>(), best);
    EXPECT_GE(v["best"].get<double>(), v["objective"].get<double>());
    best = v["best"].get<double>();
  }
  EXPECT_EQ(a["layer"].size(), 2u);
  const json b = json::parse(SpecText(html, "optimize_histogram"));
  EXPECT_EQ(b["data"]["values"].size(), 3u);
  EXPECT_EQ(b["encoding"]["y"]["aggregate"], "count");

  // In a browser every chart draws its marks (when chromium is installed).
  if (Shell("command -v chromium").code == 0) {
    const std::string flags = " --headless --no-sandbox --disable-gpu --no-first-run --disable-background-networking"
                              " --user-data-dir=" + (Root() / "chromium-profile").string() +
                              " --virtual-time-budget=5000 --dump-dom 'file://" + fs::absolute(index).string() + "'";
    const std::string dom = Shell("timeout 60 chromium" + flags + " 2>/dev/null").out;
    ASSERT_NE(dom.find("</html>"), std::string::npos) << "chromium printed no DOM";
    EXPECT_EQ(dom.find("plot failed"), dom.find("plot failed: ' + err")) << "a chart reported an error";
    int marks = 0;
    for (auto p = dom.find("class=\"marks\""); p != std::string::npos; p = dom.find("class=\"marks\"", p + 1)) ++marks;
    EXPECT_EQ(marks, static_cast<int>(summary["plots"].size()));
  }

  // A sweep around the optimum: its base parameters are the study's best set.
  const json s = Status(st);
  const json& best_set = s["sets"][0];
  r = RunTestbed("sweep --preset tiny_test --detector gt-perturbed --params-from-study " + st + " --db " + Db(st) +
                 " --vary detector.rot_noise_deg=0,3 --scenes 2 --seed 1 --no-report --no-vsd --out " +
                 (Root() / "sweep").string());
  ASSERT_EQ(r.code, 0) << r.out;
  const json sweep = ReadJson(Root() / "sweep" / "sweep.json");
  EXPECT_EQ(sweep["params"], best_set["params"]) << r.out;
  EXPECT_EQ(sweep["params"]["trans_noise_m"], 0.004);
  EXPECT_EQ(sweep["params_from_study"]["study"], st);
  EXPECT_EQ(sweep["params_from_study"]["param_set"], best_set["id"]);
}

TEST(OptimizeCli, ErrorsAreOneLineAndNameTheField) {
  const std::string st = "errors";
  const std::string db = " --db " + Db(st);
  for (const char* sub : {"init", "enqueue", "work", "status"}) {
    const Result h = RunTestbed(std::string("optimize ") + sub + " --help");
    EXPECT_EQ(h.code, 0) << h.out;
    EXPECT_NE(h.out.find("--study"), std::string::npos) << h.out;
  }
  auto one_line_error = [](const Result& r, const std::string& what) {
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
    EXPECT_NE(r.out.find(what), std::string::npos) << r.out;
  };
  one_line_error(RunTestbed("optimize init --study e --preset tiny_test --detector gt-perturbed --scenes 1 --seed 1"
                            " --score bogus --dir " + (Root() / st).string() + db),
                 "--score bogus");
  one_line_error(RunTestbed("optimize init --study e --preset tiny_test --detector nope --scenes 1 --seed 1 --dir " +
                            (Root() / st).string() + db),
                 "unknown detector 'nope'");
  ASSERT_EQ(RunTestbed("optimize init --study e --preset tiny_test --detector gt-perturbed --scenes 1 --seed 1 --dir " +
                       (Root() / st).string() + db).code, 0);
  one_line_error(RunTestbed("optimize init --study e --preset tiny_test --detector gt-perturbed --scenes 2 --seed 1 "
                            "--dir " + (Root() / st).string() + db),
                 "exists with another spec");
  one_line_error(RunTestbed("optimize work --study nope" + db), "study 'nope' is not in");
  one_line_error(RunTestbed("optimize enqueue --study e --grid foo=1,2" + db), "'foo' is not a parameter");
  one_line_error(RunTestbed("optimize enqueue --study e --params /no/such.json" + db), "/no/such.json");
  one_line_error(RunTestbed("optimize status --study e --db " + (Root() / "none.sqlite").string()),
                 "no such experiment database");
}

}  // namespace
