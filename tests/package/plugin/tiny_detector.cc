// "tiny-centroid": an out-of-tree detector for the package test (tests/package/). For every
// model it was trained on it reports one pose: the centroid of the depth points above the
// table (world z > min_height_m; world_from_cam is the sensor's calibration), identity
// rotation, score 1. It detects badly; it shows the plug-in path end to end.
#include <memory>

#include <opencv2/core.hpp>

#include "detectors/detector.h"
#include "detectors/plugin.h"

namespace {

class TinyCentroid : public testbed::Detector {
 public:
  explicit TinyCentroid(testbed::DetectorParams p) : params_(std::move(p)) {}
  std::string Name() const override { return "tiny-centroid"; }
  std::string Description() const override { return "out-of-tree test detector: centroid of points above the table"; }
  const testbed::DetectorParams& Params() const override { return params_; }
  void Train(const testbed::ModelLibrary& library, const testbed::TrainingRenderer&) override {
    ids_ = library.Ids();
  }
  testbed::Detections Detect(const testbed::Capture& capture) const override {
    const testbed::SensorImage& im = capture.Image();
    const double min_height_m = params_.Number("min_height_m");
    Eigen::Vector3d sum_in_cam = Eigen::Vector3d::Zero();
    int n = 0;
    for (int v = 0; v < im.depth.rows; ++v) {
      for (int u = 0; u < im.depth.cols; ++u) {
        const float z = im.depth.at<float>(v, u);
        if (z <= 0) continue;
        const Eigen::Vector3d p = im.intrinsics.Unproject(Eigen::Vector2d(u, v), static_cast<double>(z));
        if ((im.world_from_cam * p).z() > min_height_m) sum_in_cam += p, ++n;
      }
    }
    testbed::Detections out;
    if (n == 0) return out;
    for (int id : ids_) {
      testbed::Detection d;
      d.obj_id = id;
      d.score = 1;
      d.cam_from_obj = Eigen::Isometry3d(Eigen::Translation3d(sum_in_cam / n));
      out.detections.push_back(d);
    }
    return out;
  }

 private:
  testbed::DetectorParams params_;
  std::vector<int> ids_;
};

const bool registered = testbed::RegisterDetector(
    {"tiny-centroid", "out-of-tree test detector: centroid of points above the table",
     testbed::DetectorInfo::Kind::kPipeline,
     {testbed::ParamSpec::Number("min_height_m", 0.01, "points above this world height are objects", 0, 1)}},
    [](testbed::DetectorParams p) { return std::make_unique<TinyCentroid>(std::move(p)); });

}  // namespace
