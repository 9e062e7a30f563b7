// Paper 000's detector on rendered views: a single object on a plain background is found
// with box IoU > 0.7 within the budget; the anytime budget holds; the 6D pose from depth;
// determinism for a seed and any thread count.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <unistd.h>

#include <opencv2/imgproc.hpp>

#include "detectors/detector.h"
#include "detectors/edgelets/edgelets_detector.h"
#include "detectors/training_renderer.h"
#include "eval/pose_error.h"
#include "models/model_library.h"
#include "scenes/scene.h"

namespace testbed {
namespace {

constexpr int kObj = 11;  // the stapler

std::filesystem::path CacheRoot() {
  return std::filesystem::temp_directory_path() / ("edgelets_detect_test_" + std::to_string(::getpid()));
}

ModelLibrary OneTool() {
  const ModelLibrary full = ModelLibrary::Builtin();
  ModelLibrary lib;
  lib.Add(*full.Get(kObj));
  return lib;
}

// A camera at `distance` m, `elevation_deg` / `azimuth_deg`, rolled by `roll_deg` about its
// axis, looking at the model's box centre.
Eigen::Isometry3d Camera(const Model& m, double distance, double elevation_deg, double azimuth_deg, double roll_deg) {
  const Eigen::Vector3d c = m.info.min + 0.5 * m.info.size;
  const double el = elevation_deg * M_PI / 180, az = azimuth_deg * M_PI / 180;
  const Eigen::Vector3d eye = c + distance * Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  Eigen::Isometry3d w = LookAt(eye, c);
  w.linear() = w.linear() * Eigen::AngleAxisd(roll_deg * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return w;
}

double Iou(const std::array<double, 4>& a, const cv::Rect& b) {
  const double x0 = std::max(a[0], double(b.x)), y0 = std::max(a[1], double(b.y));
  const double x1 = std::min(a[0] + a[2], double(b.x + b.width)), y1 = std::min(a[1] + a[3], double(b.y + b.height));
  const double inter = std::max(0.0, x1 - x0) * std::max(0.0, y1 - y0);
  return inter / (a[2] * a[3] + double(b.area()) - inter);
}

class EdgeletsDetect : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    lib_ = new ModelLibrary(OneTool());
    TrainingRenderOptions o;
    o.cache_root = CacheRoot();
    o.threads = 2;
    trainer_ = new TrainingRenderer(*lib_, o);
    detector_ = MakeDetector("edgelets", kParams).release();
    detector_->Train(*lib_, *trainer_);
    // A view between the training views, rolled 25 deg, nearer than the training radius.
    view_ = new TrainingView(trainer_->Render(kObj, Camera(*lib_->Get(kObj), 0.62, 52, 37, 25)));
  }
  static void TearDownTestSuite() {
    delete view_;
    delete detector_;
    delete trainer_;
    delete lib_;
    std::filesystem::remove_all(CacheRoot());
  }
  static Capture TestCapture(int im_id = 0) { return Capture::FromSensorImage(1, im_id, view_->image); }

  static constexpr const char* kParams = R"({"views": 30, "view_radius_m": 0.7, "time_budget_ms": 2000, "threads": 2})";
  static ModelLibrary* lib_;
  static TrainingRenderer* trainer_;
  static Detector* detector_;
  static TrainingView* view_;
};
ModelLibrary* EdgeletsDetect::lib_ = nullptr;
TrainingRenderer* EdgeletsDetect::trainer_ = nullptr;
Detector* EdgeletsDetect::detector_ = nullptr;
TrainingView* EdgeletsDetect::view_ = nullptr;

TEST_F(EdgeletsDetect, SingleObjectOnPlainBackgroundFoundWithBoxIouAboveSevenTenths) {
  const Detections d = detector_->Detect(TestCapture());
  ASSERT_FALSE(d.detections.empty()) << detector_->StatisticsJson();
  const Detection& best = d.detections.front();  // highest score first
  EXPECT_EQ(best.obj_id, kObj);
  ASSERT_TRUE(best.box.has_value());
  const cv::Rect gt = cv::boundingRect(view_->mask);
  EXPECT_GT(Iou(*best.box, gt), 0.7) << "box " << (*best.box)[0] << " " << (*best.box)[1] << " " << (*best.box)[2] << " "
                                     << (*best.box)[3] << " gt " << gt;
  EXPECT_FALSE(d.stopped_at_budget);
  // 6D from the view's depth: the centre within 1 cm; the pose within 10 % of the
  // diameter by ADD-S (the stapler seen from above is nearly symmetric).
  ASSERT_TRUE(best.cam_from_obj.has_value());
  const Model& m = *lib_->Get(kObj);
  const ModelPoints pts = ModelPoints::FromMesh(m.mesh, m.info, kObj);
  const Eigen::Vector3d c = m.info.min + 0.5 * m.info.size;
  EXPECT_LT((*best.cam_from_obj * c - view_->cam_from_obj * c).norm(), 0.01);
  EXPECT_LT(AddS(*best.cam_from_obj, view_->cam_from_obj, pts), 0.1 * m.info.diameter);
}

TEST_F(EdgeletsDetect, AnytimeBudgetOfTwentyMillisecondsReturnsWithinThirty) {
  // The same trained libraries with a 20 ms wall-clock budget, on a 320 x 240 capture.
  std::unique_ptr<Detector> fast = MakeDetector("edgelets", R"({"views": 30, "view_radius_m": 0.7, "time_budget_ms": 20, "threads": 2})");
  fast->Train(*lib_, *trainer_);  // views from the cache
  SensorImage small = view_->image;
  cv::resize(view_->image.color, small.color, cv::Size(320, 240), 0, 0, cv::INTER_AREA);
  cv::resize(view_->image.depth, small.depth, cv::Size(320, 240), 0, 0, cv::INTER_NEAREST);
  small.intrinsics.width = 320, small.intrinsics.height = 240;
  small.intrinsics.fx /= 2, small.intrinsics.fy /= 2, small.intrinsics.cx = (small.intrinsics.cx - 0.5) / 2, small.intrinsics.cy = (small.intrinsics.cy - 0.5) / 2;
  // Clutter: the object repeated and noise, so that the search cannot finish early.
  cv::Mat noise(small.color.size(), CV_8UC3);
  cv::randu(noise, 0, 255);
  cv::GaussianBlur(noise, noise, cv::Size(5, 5), 0);
  cv::addWeighted(small.color, 0.6, noise, 0.4, 0, small.color);
  std::vector<double> ms;
  for (int k = 0; k < 7; ++k) {
    const Capture c = Capture::FromSensorImage(2, k, small);
    const auto t0 = std::chrono::steady_clock::now();
    fast->Detect(c);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  EXPECT_LT(ms[ms.size() / 2], 30.0);
}

TEST_F(EdgeletsDetect, DeterministicForASeedAndAnyThreadCount) {
  // Work-unit budget: the output does not depend on the machine's speed.
  const char* p1 = R"({"views": 30, "view_radius_m": 0.7, "time_budget_ms": 5, "budget_clock": "work", "threads": 1})";
  const char* p2 = R"({"views": 30, "view_radius_m": 0.7, "time_budget_ms": 5, "budget_clock": "work", "threads": 2})";
  std::unique_ptr<Detector> a = MakeDetector("edgelets", p1), b = MakeDetector("edgelets", p2);
  a->Train(*lib_, *trainer_);
  b->Train(*lib_, *trainer_);
  for (int im = 0; im < 3; ++im) {
    const Detections da = a->Detect(TestCapture(im)), db = b->Detect(TestCapture(im)), da2 = a->Detect(TestCapture(im));
    ASSERT_EQ(da.detections.size(), db.detections.size());
    ASSERT_EQ(da.detections.size(), da2.detections.size());
    EXPECT_EQ(da.stopped_at_budget, db.stopped_at_budget);
    for (std::size_t i = 0; i < da.detections.size(); ++i) {
      EXPECT_EQ(da.detections[i].obj_id, db.detections[i].obj_id);
      EXPECT_EQ(da.detections[i].score, db.detections[i].score);
      EXPECT_EQ(da.detections[i].score, da2.detections[i].score);
      EXPECT_EQ(*da.detections[i].box, *db.detections[i].box);
    }
  }
}

}  // namespace
}  // namespace testbed
