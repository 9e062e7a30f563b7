#pragma once
// Pose error functions (EVAL.md section 3; thodan/bop_toolkit pose_error.py).
//
// Pure functions, one signature style: (estimate cam_from_obj, ground-truth cam_from_obj,
// model data [, camera data]). Everything is in metres and radians; only MSPD is in
// pixels. No thresholds, no matching, no normalisation by the diameter or the image width
// here: that is bop_scoring.h's job (as in the toolkit, where eval_calc_scores.py divides
// MSSD by the diameter and multiplies MSPD by 640 / image width).
//
//   ModelPoints m = ModelPoints::FromMesh(mesh, info, obj_id);  // once per object
//   double e = Mssd(est_cam_from_obj, gt_cam_from_obj, m);      // metres
//   double p = Mspd(est_cam_from_obj, gt_cam_from_obj, K, m);   // pixels
//   ObjectDepthRenderer r(library);                             // VSD needs depth renders
//   std::vector<double> v = Vsd(est, gt, m, depth_m, K, r.Fn(), VsdOptions{});
//
// Symmetries follow misc.get_symmetry_transformations exactly: identity + the discrete
// ones; every continuous symmetry is discretised into n = ceil(pi / max_sym_disc_step)
// rotations by i * 2 pi / n about its axis (t_i = -R_i offset + offset), and when there
// are continuous symmetries the set is {cont_j * disc_i} (cont_0 = identity).
//
// Thread safety: the free functions are pure; ModelPoints is immutable after
// construction and may be shared between threads; ObjectDepthRenderer is not
// thread-safe (use one per thread).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "models/mesh.h"
#include "models/model_library.h"

namespace testbed {

class Renderer;

// The symmetry set of a model as obj_from_obj transforms (metres), identity first.
std::vector<Eigen::Isometry3d> SymmetryTransformations(const ModelInfo& info,
                                                       double max_sym_disc_step = 0.01);

// Model data the error functions need. Immutable; cheap to share (the k-d tree for
// ADD-S is held by a shared pointer).
struct ModelPoints {
  int obj_id = 0;
  // Distinct mesh vertices in the object frame, metres, ordered by decreasing distance
  // from the bounding-box centre (so bounded max searches stop early; the set is what
  // the toolkit's "pts" is, minus exact duplicates from seam splitting).
  std::vector<Eigen::Vector3d> points;
  double diameter = 0;  // metres (ModelInfo::diameter; computed when that is 0)
  Eigen::AlignedBox3d box;  // of the points, object frame
  std::vector<Eigen::Isometry3d> symmetries;  // SymmetryTransformations(info), identity first

  // Throws std::invalid_argument on a mesh without vertices.
  static ModelPoints FromMesh(const Mesh& mesh, const ModelInfo& info, int obj_id = 0,
                              double max_sym_disc_step = 0.01);
  // From bare points (e.g. tests).
  static ModelPoints FromPoints(std::vector<Eigen::Vector3d> points, const ModelInfo& info,
                                int obj_id = 0, double max_sym_disc_step = 0.01);

  // Nearest model point (object frame) to `p_obj`; squared distance in metres^2.
  double NearestSquaredDistance(const Eigen::Vector3d& p_obj) const;

  struct KdTree;
  std::shared_ptr<const KdTree> kdtree;
};

// arccos((tr(R_est^T R_gt) - 1) / 2), argument clamped to [-1, 1]; radians in [0, pi].
double RotationError(const Eigen::Isometry3d& est_cam_from_obj,
                     const Eigen::Isometry3d& gt_cam_from_obj);
// |t_est - t_gt|, metres.
double TranslationError(const Eigen::Isometry3d& est_cam_from_obj,
                        const Eigen::Isometry3d& gt_cam_from_obj);
// ADD: mean over model points of |T_est p - T_gt p|, metres.
double Add(const Eigen::Isometry3d& est_cam_from_obj, const Eigen::Isometry3d& gt_cam_from_obj,
           const ModelPoints& model);
// ADD-S (ADI): mean over points p of the distance from T_gt p to the nearest T_est q,
// metres (k-d tree query; O(n log n)).
double AddS(const Eigen::Isometry3d& est_cam_from_obj, const Eigen::Isometry3d& gt_cam_from_obj,
            const ModelPoints& model);
// MSSD: min over symmetries S of max over points of |T_est p - T_gt S p|, metres.
double Mssd(const Eigen::Isometry3d& est_cam_from_obj, const Eigen::Isometry3d& gt_cam_from_obj,
            const ModelPoints& model);
// MSPD: min over symmetries of max over points of |proj(T_est p) - proj(T_gt S p)| in
// pixels of the image with intrinsics K (not normalised by the image width).
double Mspd(const Eigen::Isometry3d& est_cam_from_obj, const Eigen::Isometry3d& gt_cam_from_obj,
            const Eigen::Matrix3d& K, const ModelPoints& model);

// ----------------------------------------------------------------------------- VSD

// What VSD asks a depth renderer for: the model `obj_id` alone at `cam_from_obj`, seen
// by a pinhole camera K of an image width x height, only the pixels of `roi` (inside
// the image). Returns CV_32F of roi.size(): z depth in metres, 0 where no surface.
struct DepthRenderRequest {
  int obj_id = 0;
  Eigen::Isometry3d cam_from_obj = Eigen::Isometry3d::Identity();
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  int width = 0, height = 0;
  cv::Rect roi;
};
using DepthRenderFn = std::function<cv::Mat(const DepthRenderRequest&)>;

// A DepthRenderFn over the sim ray caster: one Renderer holding every model of
// `library` (which must outlive it). Not thread-safe: one per thread.
class ObjectDepthRenderer {
 public:
  explicit ObjectDepthRenderer(const ModelLibrary& library);
  ~ObjectDepthRenderer();
  ObjectDepthRenderer(const ObjectDepthRenderer&) = delete;
  ObjectDepthRenderer& operator=(const ObjectDepthRenderer&) = delete;

  cv::Mat Render(const DepthRenderRequest& request);
  DepthRenderFn Fn() {
    return [this](const DepthRenderRequest& r) { return Render(r); };
  }
  double SecondsRendering() const { return seconds_; }  // accumulated wall time in Render

 private:
  std::unique_ptr<Renderer> renderer_;
  double seconds_ = 0;
};

struct VsdOptions {
  double delta = 0.015;  // visibility tolerance, metres (BOP: 15 mm)
  // Misalignment tolerances; fractions of the diameter when normalized_by_diameter.
  // Default: np.arange(0.05, 0.51, 0.05) = 0.05 + i * 0.05, i = 0..9.
  std::vector<double> taus = DefaultVsdTaus();
  bool normalized_by_diameter = true;
  enum class Cost { kStep, kTruncatedLinear };
  Cost cost = Cost::kStep;
  static std::vector<double> DefaultVsdTaus();
  bool IsValid(std::string* error) const;
};

// Visible Surface Discrepancy, one error in [0, 1] per tau (bop_toolkit vsd, visibility
// mode "bop19": a pixel without test depth counts as visible). `depth_test` is the
// image's CV_32F depth in metres (0 = invalid). Depths become distances along the rays
// (depth_im_to_dist_im). Only the pixels inside the projected bounding boxes of the
// model at both poses are rendered (pixels outside have no model depth in either render,
// so they cannot enter either mask: the result equals a full-image render). Returns all
// ones when the union of the masks is empty.
std::vector<double> Vsd(const Eigen::Isometry3d& est_cam_from_obj,
                        const Eigen::Isometry3d& gt_cam_from_obj, const ModelPoints& model,
                        const cv::Mat& depth_test, const Eigen::Matrix3d& K,
                        const DepthRenderFn& render, const VsdOptions& options = {});

// As above with the GT render given: `gt_depth_roi` (CV_32F metres) holds the pixels of
// `gt_roi` (normally SilhouetteBounds of the GT pose; empty rect = nothing visible).
// Scoring renders each GT once and reuses it for every estimate.
std::vector<double> VsdWithGtDepth(const Eigen::Isometry3d& est_cam_from_obj,
                                   const cv::Mat& gt_depth_roi, const cv::Rect& gt_roi,
                                   const ModelPoints& model, const cv::Mat& depth_test,
                                   const Eigen::Matrix3d& K, const DepthRenderFn& render,
                                   const VsdOptions& options = {});

// Pixel rectangle (clipped to the image) that holds the model's silhouette at
// cam_from_obj: the projected bounding-box corners, 1 px margin. The whole image when a
// corner is not in front of the camera; empty when the box projects outside the image.
cv::Rect SilhouetteBounds(const Eigen::Isometry3d& cam_from_obj, const ModelPoints& model,
                          const Eigen::Matrix3d& K, int width, int height);

// bop_toolkit misc.overlapping_sphere_projections (approximate): do the projections of
// two spheres of `radius` centred at the given camera-frame points overlap?
bool OverlappingSphereProjections(double radius, const Eigen::Vector3d& p1,
                                  const Eigen::Vector3d& p2);

}  // namespace testbed
