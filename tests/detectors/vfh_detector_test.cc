// Paper 000's VFH comparison: a rendered object alone before an empty background is one
// foreground cluster, matched to a training view of the right object by histogram
// intersection, its centre placed near the truth; parameters fail naming the key.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <filesystem>
#include <unistd.h>

#include "detectors/detector.h"
#include "detectors/edgelets/depth_regions.h"
#include "detectors/training_renderer.h"
#include "models/model_library.h"
#include "scenes/scene.h"

namespace testbed {
namespace {

Eigen::Isometry3d Camera(const Model& m, double distance, double elevation_deg, double azimuth_deg) {
  const Eigen::Vector3d c = m.info.min + 0.5 * m.info.size;
  const double el = elevation_deg * M_PI / 180, az = azimuth_deg * M_PI / 180;
  return LookAt(c + distance * Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)), c);
}

TEST(VfhDetector, ClusterMatchesTheRightObjectAndPlacesItsCentre) {
  const ModelLibrary full = ModelLibrary::Builtin();
  ModelLibrary lib;
  for (int id : {9, 13}) lib.Add(*full.Get(id));  // pliers (flat) and box (tall)
  TrainingRenderOptions o;
  o.cache_root = std::filesystem::temp_directory_path() / ("vfh_test_" + std::to_string(::getpid()));
  o.threads = 2;
  TrainingRenderer tr(lib, o);
  std::unique_ptr<Detector> d = MakeDetector("vfh", R"({"views": 20, "view_radius_m": 0.8})");
  d->Train(lib, tr);
  EXPECT_EQ(d->Background().frames, 1);
  for (int id : {9, 13}) {
    const TrainingView v = tr.Render(id, Camera(*lib.Get(id), 0.8, 48, 23));
    // The empty scene: no surface in view, so depth 0 everywhere.
    SensorImage empty = v.image;
    empty.depth = cv::Mat(v.image.depth.size(), CV_32F, cv::Scalar(0));  // new buffer, not v.image's
    d->LearnBackground(id, {Capture::FromSensorImage(id, 0, empty)});
    const Detections dets = d->Detect(Capture::FromSensorImage(id, 1, v.image));
    ASSERT_EQ(dets.detections.size(), 1u) << "object " << id << " " << d->StatisticsJson();
    const Detection& det = dets.detections[0];
    EXPECT_EQ(det.obj_id, id);
    EXPECT_GT(det.score, 0.5);
    ASSERT_TRUE(det.cam_from_obj.has_value());
    const Model& m = *lib.Get(id);
    const Eigen::Vector3d c = m.info.min + 0.5 * m.info.size;
    EXPECT_LT((*det.cam_from_obj * c - v.cam_from_obj * c).norm(), 0.03) << "object " << id;
  }
  std::filesystem::remove_all(o.cache_root);
}

TEST(VfhDetector, DepthRegionsSeparateNearerPixelsFromTheBackground) {
  cv::Mat bg(60, 80, CV_32F, cv::Scalar(1.0f));
  cv::Mat depth = bg.clone();
  depth(cv::Rect(10, 10, 20, 20)).setTo(0.9f);    // 10 cm nearer: foreground
  depth(cv::Rect(50, 30, 20, 20)).setTo(0.995f);  // 5 mm: noise level, background
  edgelets::RegionOptions ro;
  ro.min_area_px = 50;
  ro.margin_px = 2;
  const edgelets::ForegroundRegions r = edgelets::FindForegroundRegions(depth, bg, ro);
  ASSERT_EQ(r.boxes.size(), 1u);
  EXPECT_EQ(r.boxes[0], cv::Rect(8, 8, 24, 24));
  EXPECT_EQ(r.labels.at<int>(20, 20), 1);
  EXPECT_EQ(r.labels.at<int>(40, 60), 0);
}

TEST(VfhParams, BadValuesNameTheKey) {
  try {
    MakeDetector("vfh", R"({"stride_px": 0})");
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'stride_px'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace testbed
