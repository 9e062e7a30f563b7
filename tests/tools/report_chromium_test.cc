// The HTML report renders in a real browser: headless Chromium loads index.html from
// disk (offline: every script inlined) and vega-embed draws an SVG in every chart div.
// Skipped when chromium is not installed (tools/install_deps.sh installs it).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "eval/dataset_view.h"
#include "eval/report.h"
#include "tests/eval/eval_test_util.h"

namespace testbed {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string FindChromium() {
  const char* path = std::getenv("PATH");
  std::stringstream ss(path ? path : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(ss, dir, ':')) {
    for (const char* name : {"chromium", "chromium-browser", "google-chrome"}) {
      const fs::path p = fs::path(dir) / name;
      if (::access(p.c_str(), X_OK) == 0) return p.string();
    }
  }
  return "";
}

std::string RunCommand(const std::string& cmd) {
  std::string out;
  FILE* f = ::popen(cmd.c_str(), "r");
  if (!f) return out;
  char buf[65536];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof(buf), f)) > 0) out.append(buf, n);
  ::pclose(f);
  return out;
}

fs::path MakeRunFolder() {
  const fs::path dir = eval_test::TempDir("chromium_run");
  eval_test::GenerateDataset(dir / "dataset", 1, 3);
  const BopReader reader(dir / "dataset");
  std::vector<PoseEstimate> ests = eval_test::GtEstimates(reader, "test");
  for (PoseEstimate& e : ests) e.cam_from_obj.translation() += Eigen::Vector3d(0.01, 0, 0);
  WritePoseResults(ests, dir / "results.csv");
  json scores = {{"bop19_average_recall", 0.7}, {"precision", 0.9}, {"recall", 0.8}, {"images", 3},
                 {"time_per_image_s", 0.02}};
  for (int i = 0; i <= 5; ++i) {
    scores["pr_curve"].push_back({{"recall", 0.15 * i}, {"precision", 1 - 0.05 * i}, {"threshold", 1 - 0.2 * i}});
    scores["fppi_curve"].push_back({{"fppi", 0.2 * i}, {"detection_rate", 0.5 + 0.06 * i}, {"threshold", 1 - 0.2 * i}});
  }
  scores["breakdowns"]["visibility"] = {{"0.0-0.5", {{"recall", 0.4}}}, {"0.5-1.0", {{"recall", 0.9}}}};
  scores["breakdowns"]["clutter"] = {{"low", {{"recall", 0.9}}}, {"high", {{"recall", 0.6}}}};
  scores["breakdowns"]["distance"] = {{"near", {{"recall", 0.9}}}, {"far", {{"recall", 0.7}}}};
  scores["breakdowns"]["object"] = {{"1", {{"recall", 0.8}}}, {"10", {{"recall", 0.5}}}, {"2", {{"recall", 0.6}}}};
  std::ofstream(dir / "SCORES.json") << scores.dump(2);
  std::ofstream(dir / "bench.json") << json{{"preset", "tabletop_basic"}, {"detector", "gt-perturbed"},
                                            {"seed", 3}, {"time_per_image_s", {0.018, 0.02, 0.025}},
                                            {"dataset", "dataset/"}}
                                           .dump(2);
  return dir;
}

TEST(ReportChromium, EveryChartRendersAnSvg) {
  const std::string chromium = FindChromium();
  if (chromium.empty()) GTEST_SKIP() << "chromium not installed (tools/install_deps.sh installs it)";
  const fs::path run = MakeRunFolder();
  const ReportSummary s = WriteReport(run);
  ASSERT_EQ(s.plots.size(), 8u);
  const fs::path profile = run / "chromium-profile";
  const std::string flags =
      " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking"
      " --disable-component-update --disable-sync --user-data-dir=" + profile.string() +
      " --virtual-time-budget=5000 ";
  const std::string url = "file://" + fs::absolute(s.index_html).string();
  const std::string dom = RunCommand(chromium + flags + "--dump-dom '" + url + "' 2>/dev/null");
  ASSERT_NE(dom.find("</html>"), std::string::npos) << "chromium printed no DOM";
  EXPECT_EQ(dom.find("plot failed"), dom.find("plot failed: ' + err")) << "a chart reported an error";

  int marks = 0;
  for (std::size_t p = dom.find("class=\"marks\""); p != std::string::npos; p = dom.find("class=\"marks\"", p + 1)) {
    ++marks;
  }
  EXPECT_EQ(marks, static_cast<int>(s.plots.size()));
  // Each chart div holds its own SVG.
  for (std::size_t i = 0; i < s.plots.size(); ++i) {
    const std::size_t a = dom.find("id=\"chart-" + s.plots[i] + "\"");
    ASSERT_NE(a, std::string::npos) << s.plots[i];
    const std::size_t b = i + 1 < s.plots.size() ? dom.find("id=\"chart-" + s.plots[i + 1] + "\"") : dom.size();
    const std::string div = dom.substr(a, b - a);
    EXPECT_NE(div.find("<svg"), std::string::npos) << "chart " << s.plots[i] << " has no SVG";
    EXPECT_NE(div.find("role-mark"), std::string::npos) << "chart " << s.plots[i] << " has no marks";
  }
  // The overlays are inline images the page shows.
  EXPECT_EQ(static_cast<int>(s.overlays.size()), 3);

  // What a reader sees first: the cards, then the plots, then per object; the run's raw
  // values come last and collapsed (no <details open>), the image ids among them.
  const std::size_t headline = dom.find("id=\"headline\""), plots = dom.find("<h2>Plots</h2>"),
                    per_object = dom.find("id=\"per-object\""), run_info = dom.find("id=\"run-info\""),
                    raw = dom.find("id=\"raw\"");
  ASSERT_NE(headline, std::string::npos);
  ASSERT_NE(raw, std::string::npos) << "no collapsed raw values";
  EXPECT_LT(headline, plots);
  EXPECT_LT(plots, per_object);
  EXPECT_LT(per_object, run_info);
  EXPECT_LT(run_info, raw);
  EXPECT_EQ(dom.find("<details open"), std::string::npos);
  EXPECT_NE(dom.find("data-key=\"bench.json time_per_image_s\""), std::string::npos);
  EXPECT_EQ(dom.find("0.018,", headline), dom.find("0.018,", raw)) << "raw times above the raw section";
  // Objects sort as numbers and carry their names (the dataset is the testbed's).
  const std::size_t o1 = dom.find("data-obj=\"1\""), o2 = dom.find("data-obj=\"2\""),
                    o10 = dom.find("data-obj=\"10\"");
  ASSERT_NE(o10, std::string::npos);
  EXPECT_LT(o1, o2);
  EXPECT_LT(o2, o10);
  EXPECT_NE(dom.find(">1 cereal_box<", o1), std::string::npos);
  // Times of 18-25 ms are drawn in ms, and the axis says so.
  EXPECT_NE(dom.find("time per image (ms)"), std::string::npos);
  // The page fits the window: nothing scrolls sideways in headless Chromium's default
  // 800 px window (the narrower case; the screenshot below is 1200 px).
  EXPECT_NE(dom.find("data-overflow-px=\"0\""), std::string::npos) << "the page is wider than an 800 px window";

  // A screenshot is produced (what a person would look at).
  const fs::path shot = run / "report.png";
  RunCommand(chromium + flags + "--window-size=1200,3000 --screenshot=" + shot.string() + " '" + url + "' 2>/dev/null");
  EXPECT_TRUE(fs::exists(shot));
  if (fs::exists(shot)) {
    EXPECT_GT(fs::file_size(shot), 50000u);
  }
}

std::size_t Count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

// testbed view's page: every shown instance has its layers and table row, the estimates
// panel is there, the chart draws, and the object filter (carried in the URL) hides
// exactly the other objects' rows.
TEST(DatasetViewChromium, LayersEstimatesAndObjectFilter) {
  const std::string chromium = FindChromium();
  if (chromium.empty()) GTEST_SKIP() << "chromium not installed (tools/install_deps.sh installs it)";
  const fs::path run = MakeRunFolder();
  DatasetViewOptions o;
  o.out_file = run / "view" / "index.html";
  o.results_file = run / "results.csv";
  const DatasetViewSummary s = WriteDatasetView(run / "dataset", o);
  const BopReader reader(run / "dataset");
  const BopScene scene = reader.LoadScene("test", 0);
  int gts = 0, gts_obj1 = 0;
  for (const auto& [im_id, image] : scene.images) {
    gts += static_cast<int>(image.gts.size());
    for (const BopGt& gt : image.gts) gts_obj1 += gt.obj_id == 1;
  }
  ASSERT_EQ(s.images_shown, 3);
  EXPECT_EQ(s.instances_shown, gts);
  EXPECT_GT(gts_obj1, 0);
  EXPECT_EQ(s.estimates_shown, std::min(gts, 3 * o.max_estimates));

  const fs::path profile = run / "chromium-profile-view";
  const std::string flags =
      " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking"
      " --disable-component-update --disable-sync --user-data-dir=" + profile.string() +
      " --virtual-time-budget=5000 ";
  const std::string url = "file://" + fs::absolute(s.html).string() + "#obj=1";
  const std::string dom = RunCommand(chromium + flags + "--dump-dom '" + url + "' 2>/dev/null");
  ASSERT_NE(dom.find("</html>"), std::string::npos) << "chromium printed no DOM";
  EXPECT_NE(dom.find("role-mark"), std::string::npos) << "the visib_fract chart drew nothing";
  EXPECT_EQ(Count(dom, "class=\"mask\""), static_cast<std::size_t>(gts));
  EXPECT_GE(Count(dom, "class=\"sil\""), static_cast<std::size_t>(gts) / 2);
  EXPECT_EQ(Count(dom, "<tr class=\"inst\""), static_cast<std::size_t>(gts_obj1)) << "rows of object 1 shown";
  EXPECT_EQ(Count(dom, "<tr class=\"inst hidden\""), static_cast<std::size_t>(gts - gts_obj1)) << "others hidden";
  EXPECT_EQ(Count(dom, "class=\"panel est\""), 3u);
  EXPECT_NE(dom.find("data-overflow-px=\"0\""), std::string::npos) << "the page is wider than the window";
}

}  // namespace
}  // namespace testbed
