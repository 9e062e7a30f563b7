// HTML report from a fixture run folder: a generated BOP dataset, perturbed GT
// estimates, hand-written bench.json / SCORES.json.
#include "eval/report.h"
#include "eval/dataset_view.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <regex>

#include "eval_test_util.h"

namespace testbed {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t pos = text.find(what); pos != std::string::npos; pos = text.find(what, pos + 1)) ++n;
  return n;
}

// GT poses moved by ~3 degrees and ~8 mm, plus one estimate of a wrong object.
std::vector<PoseEstimate> PerturbedEstimates(const BopReader& reader) {
  std::vector<PoseEstimate> ests = eval_test::GtEstimates(reader, "test");
  RandomStream rng(11);
  for (PoseEstimate& e : ests) {
    const Eigen::Vector3d axis = Eigen::Vector3d(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1)).normalized();
    e.cam_from_obj = e.cam_from_obj * Eigen::AngleAxisd(3.0 * M_PI / 180.0, axis);
    e.cam_from_obj.translation() += Eigen::Vector3d(0.008, -0.004, 0.0);
    e.score = rng.Uniform(0.5, 1.0);
    e.time_s = 0.012 + 0.002 * e.im_id;
  }
  PoseEstimate fp = ests.front();
  fp.cam_from_obj.translation() += Eigen::Vector3d(0.06, 0.03, 0);
  fp.score = 0.2;
  ests.push_back(fp);
  return ests;
}

json FixtureScores() {
  json s = {{"bop19_average_recall", 0.8125},
            {"bop19_average_recall_vsd", 0.7625},
            {"bop19_average_recall_mssd", 0.8375},
            {"bop19_average_recall_mspd", 0.8375},
            {"precision", 0.875},
            {"recall", 0.8},
            {"fppi", 0.333},
            {"auc", 0.71},
            {"time_per_image_s", 0.014},
            {"images", 3}};
  s["pr_curve"] = json::array();
  for (int i = 0; i <= 10; ++i) {
    s["pr_curve"].push_back({{"recall", 0.08 * i}, {"precision", 1.0 - 0.0123 * i}, {"threshold", 1.0 - 0.1 * i}});
  }
  s["fppi_curve"] = json::array();
  for (int i = 0; i <= 10; ++i) {
    s["fppi_curve"].push_back({{"fppi", 0.05 * i * i}, {"detection_rate", 0.3 + 0.05 * i}, {"threshold", 1.0 - 0.1 * i}});
  }
  json vis = json::object(), clutter = json::object(), dist = json::object(), obj = json::object();
  const char* bins[] = {"0.0-0.2", "0.2-0.4", "0.4-0.6", "0.6-0.8", "0.8-1.0"};
  for (int i = 0; i < 5; ++i) {
    vis[bins[i]] = {{"bop19_average_recall", 0.2 + 0.15 * i}, {"recall", 0.25 + 0.15 * i}, {"targets", 3 + i}};
    clutter[bins[i]] = {{"recall", 0.9 - 0.1 * i}, {"targets", 4}};
  }
  dist["0.6-0.8 m"] = {{"recall", 0.9}};
  dist["0.8-1.0 m"] = {{"recall", 0.7}};
  obj["1"] = {{"bop19_average_recall", 0.91}, {"recall", 0.95}, {"targets", 3}};
  obj["2"] = {{"bop19_average_recall", 0.6543}, {"recall", 0.7}, {"targets", 3}};
  obj["5"] = {{"recall", 0.5}, {"targets", 2}};  // AR absent for this one
  s["breakdowns"] = {{"object", obj}, {"visibility", vis}, {"clutter", clutter}, {"distance", dist}};
  return s;
}

json FixtureBench() {
  return {{"preset", "tabletop_basic"},
          {"detector", "gt-perturbed"},
          {"params", {{"sigma_t_m", 0.008}, {"sigma_r_deg", 3.0}}},
          {"seed", 5},
          {"scenes", 1},
          {"images", 3},
          {"time_per_image_s", {0.0121, 0.0143, 0.0165}},
          {"time_split_s", {{"generate", 1.2}, {"detect", 0.04}, {"eval", 0.5}}},
          {"dataset", "dataset/"}};
}

// Builds the run folder once for all tests of this file.
const fs::path& FixtureRun() {
  static const fs::path run = [] {
    const fs::path dir = eval_test::TempDir("report_run");
    eval_test::GenerateDataset(dir / "dataset", 1, 5);
    const BopReader reader(dir / "dataset");
    WritePoseResults(PerturbedEstimates(reader), dir / "results.csv");
    std::ofstream(dir / "SCORES.json") << FixtureScores().dump(2);
    std::ofstream(dir / "bench.json") << FixtureBench().dump(2);
    return dir;
  }();
  return run;
}

TEST(Report, WritesSelfContainedPageWithSpecsAndOverlays) {
  const fs::path run = FixtureRun();
  const ReportSummary s = WriteReport(run);
  ASSERT_EQ(s.index_html, run / "report" / "index.html");
  ASSERT_TRUE(fs::exists(s.index_html));
  const std::string html = ReadAll(s.index_html);

  const std::vector<std::string> expected = {"pr", "fppi", "visibility", "clutter", "distance",
                                             "object", "time_hist", "time_line"};
  EXPECT_EQ(s.plots, expected);
  EXPECT_EQ(Count(html, "class=\"chart\""), static_cast<int>(expected.size()));
  EXPECT_NE(html.find("data-plots=\"8\""), std::string::npos);
  // Self-contained: the three libraries inlined, nothing fetched.
  EXPECT_NE(html.find("vegaEmbed"), std::string::npos);
  EXPECT_GT(html.size(), 700000u);
  EXPECT_EQ(html.find("<script src="), std::string::npos);
  EXPECT_EQ(html.find("cdn.jsdelivr"), std::string::npos);

  // Each spec parses and carries the data of SCORES.json / bench.json.
  auto spec_of = [&](const std::string& id) {
    const std::string open = "<script type=\"application/json\" id=\"spec-" + id + "\">";
    const std::size_t a = html.find(open);
    EXPECT_NE(a, std::string::npos) << id;
    const std::size_t b = html.find("</script>", a);
    return json::parse(html.substr(a + open.size(), b - a - open.size()));
  };
  const json pr = spec_of("pr");
  ASSERT_EQ(pr["data"]["values"].size(), 11u);
  EXPECT_DOUBLE_EQ(pr["data"]["values"][10]["recall"].get<double>(), 0.8);
  EXPECT_DOUBLE_EQ(pr["data"]["values"][10]["precision"].get<double>(), 1.0 - 0.123);
  EXPECT_EQ(pr["encoding"]["x"]["field"], "recall");
  const json fppi = spec_of("fppi");
  EXPECT_DOUBLE_EQ(fppi["data"]["values"][10]["detection_rate"].get<double>(), 0.8);
  const json vis = spec_of("visibility");
  ASSERT_EQ(vis["data"]["values"].size(), 10u);  // 5 bins x (AR, recall)
  EXPECT_EQ(vis["data"]["values"][0]["bin"], "0.0-0.2");
  EXPECT_EQ(vis["encoding"]["x"]["sort"][4], "0.8-1.0");  // file order kept
  EXPECT_EQ(spec_of("clutter")["data"]["values"].size(), 5u);
  EXPECT_EQ(spec_of("object")["data"]["values"].size(), 5u);  // 2 + 2 + 1
  const json hist = spec_of("time_hist");
  ASSERT_EQ(hist["data"]["values"].size(), 3u);
  EXPECT_NEAR(hist["data"]["values"][2]["time_ms"].get<double>(), 16.5, 1e-9);

  // Headline, reference note, run info, per-object table.
  EXPECT_NE(html.find("reference detector, not a pipeline"), std::string::npos);
  EXPECT_NE(html.find("data-key=\"bop19_average_recall\"><div class=\"v\">0.812"), std::string::npos);
  EXPECT_EQ(html.find("data-key=\"success_rate\""), std::string::npos);  // absent stays absent
  EXPECT_NE(html.find("<th>preset</th><td>tabletop_basic</td>"), std::string::npos);
  EXPECT_NE(html.find("sigma_r_deg"), std::string::npos);
  EXPECT_NE(html.find("<td class=\"n\">0.654</td>"), std::string::npos);

  // Overlays: one PNG per image with estimates (3), embedded, different from the RGB.
  ASSERT_EQ(s.overlays.size(), 3u);
  EXPECT_EQ(Count(html, "src=\"data:image/png;base64,"), 3);
  const BopReader reader(run / "dataset");
  const BopScene scene = reader.LoadScene("test", 0);
  for (int im = 0; im < 3; ++im) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d_%06d.png", 0, im);
    const fs::path png = run / "report" / "overlays" / name;
    ASSERT_TRUE(fs::exists(png)) << png;
    const cv::Mat overlay = cv::imread(png.string(), cv::IMREAD_COLOR);
    const cv::Mat rgb = reader.LoadRgb(scene, im);
    ASSERT_EQ(overlay.size(), rgb.size());
    cv::Mat diff;
    cv::absdiff(overlay, rgb, diff);
    std::vector<cv::Mat> ch;
    cv::split(diff, ch);
    const cv::Mat changed = cv::max(cv::max(ch[0], ch[1]), ch[2]);
    const int n_changed = cv::countNonZero(changed > 30);
    EXPECT_GT(n_changed, 500) << png;
    EXPECT_LT(n_changed, rgb.total() / 4) << png;  // outlines, not fills
    // Both colours are there: green GT (B 60, G 220, R 60) and orange-red estimates.
    cv::Mat green, red;
    cv::inRange(overlay, cv::Scalar(40, 200, 40), cv::Scalar(80, 240, 80), green);
    cv::inRange(overlay, cv::Scalar(0, 70, 235), cv::Scalar(20, 110, 255), red);
    EXPECT_GT(cv::countNonZero(green), 100) << png;
    EXPECT_GT(cv::countNonZero(red), 100) << png;
  }
}

TEST(Report, ToleratesAbsentKeysAndFiles) {
  const fs::path dir = eval_test::TempDir("report_minimal");
  fs::create_directories(dir);
  std::ofstream(dir / "SCORES.json") << R"({"recall": 0.5, "images": 2, "breakdowns": {}})";
  const ReportSummary s = WriteReport(dir);
  EXPECT_TRUE(s.plots.empty());
  EXPECT_TRUE(s.overlays.empty());
  EXPECT_FALSE(s.notes.empty());
  const std::string html = ReadAll(s.index_html);
  EXPECT_NE(html.find("data-plots=\"0\""), std::string::npos);
  EXPECT_NE(html.find("absent (an eval output folder)"), std::string::npos);
  EXPECT_EQ(html.find("reference detector"), std::string::npos);
  EXPECT_NE(html.find("data-key=\"recall\""), std::string::npos);
}

TEST(Report, ErrorsNameTheFile) {
  const fs::path dir = eval_test::TempDir("report_errors");
  fs::create_directories(dir);
  try {
    WriteReport(dir);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("SCORES.json"), std::string::npos) << e.what();
  }
  std::ofstream(dir / "SCORES.json") << "{}";
  ReportOptions o;
  o.npm_dir = dir / "no_npm";
  try {
    WriteReport(dir, o);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("vega.min.js"), std::string::npos) << e.what();
  }
  std::ofstream(dir / "bench.json") << R"({"dataset": 3})";
  try {
    WriteReport(dir);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bench.json: field dataset"), std::string::npos) << e.what();
  }
  o = {};
  o.overlay_images = -1;
  EXPECT_THROW(WriteReport(dir, o), std::invalid_argument);
}

// testbed view: counts of what the page shows, and one-line errors naming the file with
// nothing left at the output path.
TEST(DatasetView, CountsAndErrorsNameTheFile) {
  const fs::path dir = eval_test::TempDir("dataset_view");
  eval_test::GenerateDataset(dir / "data", 2, 5);
  DatasetViewOptions o;
  o.out_file = dir / "v.html";
  o.max_images = 4;
  const DatasetViewSummary s = WriteDatasetView(dir / "data", o);
  EXPECT_EQ(s.images_total, 6);
  EXPECT_EQ(s.images_shown, 4);
  const std::string html = ReadAll(o.out_file);
  EXPECT_FALSE(s.obj_ids.empty());
  EXPECT_TRUE(std::is_sorted(s.obj_ids.begin(), s.obj_ids.end()));
  EXPECT_NE(html.find("data-images=\"4\""), std::string::npos);
  int rows = 0;
  for (std::size_t p = html.find("<tr class=\"inst\""); p != std::string::npos; p = html.find("<tr class=\"inst\"", p + 1)) {
    ++rows;
  }
  EXPECT_EQ(rows, s.instances_shown);
  EXPECT_GT(rows, 4);
  o.scene_id = 1;
  EXPECT_EQ(WriteDatasetView(dir / "data", o).images_total, 3);

  auto error_of = [&](const fs::path& dataset, const DatasetViewOptions& opt) -> std::string {
    fs::remove(opt.out_file);
    try {
      WriteDatasetView(dataset, opt);
    } catch (const std::exception& e) {
      EXPECT_FALSE(fs::exists(opt.out_file)) << "a page was left behind";
      return e.what();
    }
    return "";
  };
  o.scene_id = 7;
  EXPECT_NE(error_of(dir / "data", o).find("no complete scene 7"), std::string::npos);
  o.scene_id = -1;
  EXPECT_NE(error_of(dir / "missing", o).find("missing: not a BOP dataset folder"), std::string::npos);
  std::ofstream(dir / "bad.csv") << "scene_id,im_id,obj_id,score,R,t,time\n0,0,1,0.5,1 0 0,1 2 3,0.1\n";
  o.results_file = dir / "bad.csv";
  EXPECT_NE(error_of(dir / "data", o).find("bad.csv"), std::string::npos);
  o = {};
  o.out_file = dir / "v.html";
  o.max_images = 0;
  EXPECT_NE(error_of(dir / "data", o).find("max_images"), std::string::npos);
}

}  // namespace
}  // namespace testbed
