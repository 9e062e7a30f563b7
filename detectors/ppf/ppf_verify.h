#pragma once
// Shared by the depth baselines (ppf, ppf_opencv, linemod): the scene cloud of a depth
// image, OpenCV ICP of a model's camera-facing points (cv::ppf_match_3d::ICP, point-to-
// plane, few levels) and the verification of pose hypotheses (view-dependent
// re-scoring, ICP of the best, threshold, separated top-n). Implemented in
// ppf_detector.cc; OpenCV stays out of this header.
//
//   SceneCloud scene = PrepareScene(image, 2, 0.005);
//   std::vector<Verified> v = Verify(model, hypotheses, scene, options, &stats);
#include <Eigen/Geometry>
#include <vector>

#include "detectors/detector.h"
#include "detectors/ppf/ppf_model.h"
#include "sim/frame.h"

namespace testbed {
namespace ppf {

struct SceneCloud {
  std::vector<Eigen::Vector3f> points, normals;  // camera frame, every stride-th pixel, valid normals only
  std::vector<float> depth;                      // the full image, metres (0 invalid)
  std::vector<Eigen::Vector3f> normal_image;     // the full image's normals (NaN unknown)
  // The full image's world heights, metres (+inf invalid; empty: table_margin_m 0).
  // Re-scoring treats pixels below the table margin as the support plane.
  std::vector<float> height;
  double support_m = 0;  // the table margin
  CameraIntrinsics intrinsics;
};

// Image 0's depth -> points with normals, every `stride` pixels, dropping points below
// world height `table_margin_m` (0: keep all).
SceneCloud PrepareScene(const SensorImage& image, int stride, double table_margin_m);

struct VerifyOptions {
  int clusters = 20, icp_candidates = 4, icp_iterations = 50, icp_levels = 3, top_n = 1;
  double icp_tolerance = 0.005, tau_rel = 0.03, score_threshold = 0.45, max_normal_deg = 25;
  bool boundary = true;
};

// The verification's parameters, shared by the depth baselines' ParamSpecs: icp_candidates,
// icp_iterations, icp_levels, icp_tolerance, rescore_tau_rel, rescore_normal_deg,
// score_threshold, top_n. VerifyOptionsFrom reads them back; `clusters` is the caller's.
std::vector<ParamSpec> VerifyParamSpecs();
VerifyOptions VerifyOptionsFrom(const DetectorParams& p, int clusters);

struct Verified {
  Eigen::Isometry3d cam_from_obj = Eigen::Isometry3d::Identity();
  RescoreResult rescore;
};

struct VerifyStats {
  // icp_residual: sum of OpenCV's ICP residuals below 1 (it reports ~1e9 for failed runs), over icp_converged.
  double icp_runs = 0, icp_converged = 0, icp_residual = 0, time_rescore_s = 0, time_icp_s = 0;
};

// ICP of `m`'s camera-facing points at `start` onto the scene points within 0.75 x
// diameter of their mean. False when either side has fewer than 6 points or ICP fails.
bool RefineIcp(const PpfModel& m, const SceneCloud& scene, const Eigen::Isometry3d& start, const VerifyOptions& o,
               Eigen::Isometry3d* refined, double* residual);

// The first o.clusters hypotheses re-scored, the best o.icp_candidates refined by ICP
// (kept when the score does not drop), then the separated (> diameter / 2) top_n with
// score >= o.score_threshold, best first.
std::vector<Verified> Verify(const PpfModel& m, const std::vector<Eigen::Isometry3d>& hypotheses,
                             const SceneCloud& scene, const VerifyOptions& o, VerifyStats* stats);

// One Detection per verified pose of model `obj_id` (score: the re-score), seen by `camera`.
inline void AppendDetections(const std::vector<Verified>& found, int obj_id, const std::string& camera,
                             Detections* out) {
  for (const Verified& v : found) {
    Detection d;
    d.obj_id = obj_id;
    d.score = v.rescore.score;
    d.cam_from_obj = v.cam_from_obj;
    d.sensor = camera;
    out->detections.push_back(d);
  }
}

}  // namespace ppf
}  // namespace testbed
