// BOP results files: round trips and the documented error for every kind of bad line.
#include "eval/results_io.h"

#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include "eval_test_util.h"

namespace testbed {
namespace {

std::vector<PoseEstimate> RandomEstimates(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, 1);
  std::vector<PoseEstimate> out;
  for (int i = 0; i < n; ++i) {
    PoseEstimate e;
    e.scene_id = i / 7;
    e.im_id = i % 5;
    e.obj_id = 1 + i % 3;
    e.score = std::abs(g(rng));
    e.cam_from_obj.linear() =
        Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized().toRotationMatrix();
    e.cam_from_obj.translation() = Eigen::Vector3d(g(rng) * 0.1, g(rng) * 0.1, 1 + g(rng) * 0.1);
    e.time_s = i % 4 == 0 ? -1 : 0.25;
    out.push_back(e);
  }
  return out;
}

TEST(PoseResults, RoundTripThroughAFile) {
  const std::vector<PoseEstimate> a = RandomEstimates(40, 1);
  const auto dir = eval_test::TempDir("csv");
  std::filesystem::create_directories(dir);
  WritePoseResults(a, dir / "m_ds-test.csv");
  const std::vector<PoseEstimate> b = ReadPoseResults(dir / "m_ds-test.csv");
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].scene_id, b[i].scene_id);
    EXPECT_EQ(a[i].im_id, b[i].im_id);
    EXPECT_EQ(a[i].obj_id, b[i].obj_id);
    EXPECT_EQ(a[i].score, b[i].score);  // shortest round-trip form: exact
    EXPECT_EQ(a[i].time_s, b[i].time_s);
    EXPECT_TRUE(a[i].cam_from_obj.linear() == b[i].cam_from_obj.linear());
    EXPECT_NEAR((a[i].cam_from_obj.translation() - b[i].cam_from_obj.translation()).norm(), 0, 1e-15);
  }
  // Deterministic: writing again gives the same bytes (t may differ in the last digit
  // after the mm -> m conversion, everything else is exact).
  EXPECT_EQ(FormatPoseResults(a), FormatPoseResults(a));
  const std::string text = FormatPoseResults(a);
  EXPECT_EQ(text.substr(0, text.find('\n')), "scene_id,im_id,obj_id,score,R,t,time");
  std::filesystem::remove_all(dir);
}

TEST(PoseResults, TranslationIsWrittenInMillimetres) {
  PoseEstimate e;
  e.scene_id = 1;
  e.im_id = 2;
  e.obj_id = 3;
  e.score = 0.5;
  e.cam_from_obj.translation() = Eigen::Vector3d(0.1, -0.25, 1.5);
  e.time_s = 0.125;
  EXPECT_EQ(FormatPoseResults({e}),
            "scene_id,im_id,obj_id,score,R,t,time\n1,2,3,0.5,1 0 0 0 1 0 0 0 1,100 -250 1500,0.125\n");
  const auto b = ParsePoseResults("scene_id,im_id,obj_id,score,R,t,time\r\n"
                                  "1,2,3,0.5,1 0 0 0 1 0 0 0 1,100 -250 1500,0.125\r\n\r\n",
                                  "x.csv");
  ASSERT_EQ(b.size(), 1u);
  EXPECT_NEAR((b[0].cam_from_obj.translation() - e.cam_from_obj.translation()).norm(), 0, 1e-15);
}

TEST(PoseResults, EmptyWithHeaderIsAnEmptyList) {
  EXPECT_TRUE(ParsePoseResults("scene_id,im_id,obj_id,score,R,t,time\n", "r.csv").empty());
  EXPECT_TRUE(ParsePoseResults("scene_id,im_id,obj_id,score,R,t,time", "r.csv").empty());
}

std::string ErrorOf(const std::string& text) {
  try {
    ParsePoseResults(text, "r.csv");
  } catch (const ResultsError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(PoseResults, EveryBadLineNamesFileLineAndField) {
  const std::string h = "scene_id,im_id,obj_id,score,R,t,time\n";
  const std::string good = "1,2,3,0.9,1 0 0 0 1 0 0 0 1,0 0 500,0.1\n";
  EXPECT_EQ(ErrorOf(""), "r.csv:1: missing header: expected 'scene_id,im_id,obj_id,score,R,t,time', the file is empty");
  EXPECT_EQ(ErrorOf(good),
            "r.csv:1: missing header: expected 'scene_id,im_id,obj_id,score,R,t,time', got "
            "'1,2,3,0.9,1 0 0 0 1 0 0 0 1,0 0 500,0.1'");
  EXPECT_EQ(ErrorOf("scene_id,im_id,obj_id,score,R,t\n"),
            "r.csv:1: missing header: expected 'scene_id,im_id,obj_id,score,R,t,time', got "
            "'scene_id,im_id,obj_id,score,R,t'");
  EXPECT_EQ(ErrorOf(h + good + "1,2,3,0.9,1 0 0 0 1 0 0 0 1,0 0 500\n"),
            "r.csv:3: expected 7 comma-separated fields (scene_id,im_id,obj_id,score,R,t,time), got 6");
  EXPECT_EQ(ErrorOf(h + "x,2,3,0.9,1 0 0 0 1 0 0 0 1,0 0 500,0.1\n"),
            "r.csv:2: field scene_id: expected a non-negative integer, got 'x'");
  EXPECT_EQ(ErrorOf(h + "1,-2,3,0.9,1 0 0 0 1 0 0 0 1,0 0 500,0.1\n"),
            "r.csv:2: field im_id: expected a non-negative integer, got '-2'");
  EXPECT_EQ(ErrorOf(h + "1,2,3.5,0.9,1 0 0 0 1 0 0 0 1,0 0 500,0.1\n"),
            "r.csv:2: field obj_id: expected a non-negative integer, got '3.5'");
  EXPECT_EQ(ErrorOf(h + "1,2,3,high,1 0 0 0 1 0 0 0 1,0 0 500,0.1\n"),
            "r.csv:2: field score: expected a finite number, got 'high'");
  EXPECT_EQ(ErrorOf(h + "1,2,3,nan,1 0 0 0 1 0 0 0 1,0 0 500,0.1\n"),
            "r.csv:2: field score: expected a finite number, got 'nan'");
  EXPECT_EQ(ErrorOf(h + good + good + "1,2,3,0.9,1 0 0 0 1 0 0 0,0 0 500,0.1\n"),
            "r.csv:4: field R: expected 9 numbers, got 8");
  EXPECT_EQ(ErrorOf(h + "1,2,3,0.9,1 0 0 0 1 0 0 0 one,0 0 500,0.1\n"),
            "r.csv:2: field R: value 9 'one' is not a finite number");
  EXPECT_EQ(ErrorOf(h + "1,2,3,0.9,2 0 0 0 1 0 0 0 1,0 0 500,0.1\n"),
            "r.csv:2: field R: not a rotation matrix (max |R^T R - I| = 3, det = 2)");
  EXPECT_EQ(ErrorOf(h + "1,2,3,0.9,-1 0 0 0 1 0 0 0 1,0 0 500,0.1\n"),
            "r.csv:2: field R: not a rotation matrix (max |R^T R - I| = 0, det = -1)");
  EXPECT_EQ(ErrorOf(h + "1,2,3,0.9,1 0 0 0 1 0 0 0 1,0 500,0.1\n"),
            "r.csv:2: field t: expected 3 numbers, got 2");
  EXPECT_EQ(ErrorOf(h + "1,2,3,0.9,1 0 0 0 1 0 0 0 1,0 0 inf,0.1\n"),
            "r.csv:2: field t: value 3 'inf' is not a finite number");
  EXPECT_EQ(ErrorOf(h + "1,2,3,0.9,1 0 0 0 1 0 0 0 1,0 0 500,\n"),
            "r.csv:2: field time: expected a number (seconds, -1 = unknown), got ''");
  EXPECT_EQ(ErrorOf(h + "1,2,3,0.9,1 0 0 0 1 0 0 0 1,0 0 500,soon\n"),
            "r.csv:2: field time: expected a number (seconds, -1 = unknown), got 'soon'");
  // A file that does not exist.
  EXPECT_THROW(ReadPoseResults("/nonexistent/r.csv"), ResultsError);
}

TEST(Detections2d, RoundTripAndCompressedRle) {
  Detection2d d;
  d.scene_id = 1;
  d.image_id = 4;
  d.category_id = 7;
  d.score = 0.75;
  d.bbox = {10.5, 20, 30, 40};
  d.has_segmentation = true;
  d.segmentation.height = 3;
  d.segmentation.width = 2;
  d.segmentation.counts = {1, 4, 1};
  d.time_s = 0.5;
  Detection2d e = d;
  e.has_segmentation = false;
  e.time_s = -1;
  const std::string text = FormatDetections2d({d, e});
  const std::vector<Detection2d> b = ParseDetections2d(text, "d.json");
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(b[0].bbox, d.bbox);
  EXPECT_TRUE(b[0].has_segmentation);
  EXPECT_EQ(b[0].segmentation.counts, d.segmentation.counts);
  EXPECT_EQ(b[0].segmentation.height, 3);
  EXPECT_EQ(b[0].time_s, 0.5);
  EXPECT_FALSE(b[1].has_segmentation);
  EXPECT_EQ(FormatDetections2d(b), text);
  // pycocotools' rleToString of runs [1, 4, 1, 6]: runs after the second are stored as
  // differences to the run two before (6 - 4 = 2); each value fits one character + 48.
  EXPECT_EQ(DecodeCocoRleString("1412"), (std::vector<int>{1, 4, 1, 6}));
  EXPECT_EQ(DecodeCocoRleString("141"), (std::vector<int>{1, 4, 1}));
  EXPECT_THROW(DecodeCocoRleString("1 4"), std::invalid_argument);
  const auto c = ParseDetections2d(
      R"([{"scene_id": 1, "image_id": 2, "category_id": 3, "score": 0.5, "bbox": [0, 0, 1, 1],
           "segmentation": {"counts": "141", "size": [3, 2]}, "time": 0.1}])",
      "c.json");
  EXPECT_EQ(c[0].segmentation.counts, (std::vector<int>{1, 4, 1}));
}

std::string DetError(const std::string& text) {
  try {
    ParseDetections2d(text, "d.json");
  } catch (const ResultsError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Detections2d, BadInputNamesTheField) {
  const std::string ok_head = R"([{"scene_id": 1, "image_id": 2, "category_id": 3, "score": 0.5, )";
  EXPECT_EQ(DetError("{}"), "d.json: expected a JSON list of detections");
  EXPECT_EQ(DetError(R"([{"image_id": 2}])"), "d.json: [0].scene_id: missing");
  EXPECT_EQ(DetError(ok_head + R"("bbox": [0, 0, 1]}])"),
            "d.json: [0].bbox: expected 4 numbers [x, y, w, h], got [0,0,1]");
  EXPECT_EQ(DetError(R"([{"scene_id": -1, "image_id": 2, "category_id": 3, "score": 0.5, "bbox": [0,0,1,1]}])"),
            "d.json: [0].scene_id: expected a non-negative integer, got -1");
  EXPECT_EQ(DetError(ok_head + R"("bbox": [0, 0, 1, 1], "segmentation": {"counts": [1, 2], "size": [3, 2]}}])"),
            "d.json: [0].segmentation: runs sum to 3, expected height x width = 6");
  EXPECT_EQ(DetError(ok_head + R"("bbox": [0, 0, 1, "a"]}])"),
            "d.json: [0].bbox[3]: expected a finite number, got \"a\"");
  EXPECT_NE(DetError("[{").find("d.json: invalid JSON"), std::string::npos);
  EXPECT_TRUE(ParseDetections2d("[]", "d.json").empty());
}

}  // namespace
}  // namespace testbed
