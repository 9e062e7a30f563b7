// TOD learning (paper 003, 3.1 / 4.1): the template object on a board with two
// chessboard fiducials, rotated in front of a simulated Kinect v1; pose from the
// fiducials, region of interest from a box pass-through filter plus radius outlier
// removal on the depth cloud. See learning.h.
#include "detectors/tod/learning.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "detectors/tod/learning_board.h"
#include "detectors/tod/learning_fiducials.h"
#include "detectors/tod/learning_roi.h"
#include "models/model_library.h"
#include "core/random.h"
#include "scenes/generators.h"
#include "sim/color_camera.h"
#include "sim/depth_cloud.h"
#include "sim/renderer.h"
#include "sim/sensor.h"
#include "core/parallel.h"

namespace testbed {
namespace {

using tod_learning::BoardGeometry;

void Check(bool ok, const std::string& field, const std::string& constraint, double value) {
  if (ok) return;
  std::ostringstream s;
  s << "LearnOptions." << field << " = " << value << ": " << constraint;
  throw std::invalid_argument(s.str());
}

void Validate(const LearnOptions& o) {
  Check(o.views >= 1 && o.views <= 100000, "views", "must be in [1, 100000]", o.views);
  Check(std::isfinite(o.distance_m) && o.distance_m > 0.1 && o.distance_m < 20, "distance_m",
        "must be in (0.1, 20) metres", o.distance_m);
  Check(std::isfinite(o.elevation_deg) && o.elevation_deg > 0 && o.elevation_deg < 90,
        "elevation_deg", "must be in (0, 90) degrees", o.elevation_deg);
  Check(o.color_width >= 64 && o.color_width <= 8192, "color_width", "must be in [64, 8192]",
        o.color_width);
  Check(o.color_height >= 64 && o.color_height <= 8192, "color_height",
        "must be in [64, 8192]", o.color_height);
  Check(o.depth_width >= 32 && o.depth_width <= 4096, "depth_width", "must be in [32, 4096]",
        o.depth_width);
  Check(o.depth_height >= 32 && o.depth_height <= 4096, "depth_height",
        "must be in [32, 4096]", o.depth_height);
  Check(o.threads >= 0, "threads", "must be >= 0 (0 = all cores)", o.threads);
  Check(std::isfinite(o.light_scale) && o.light_scale > 0 && o.light_scale <= 4, "light_scale",
        "must be in (0, 4]", o.light_scale);
  Check(std::isfinite(o.color_noise_sigma) && o.color_noise_sigma >= -1 &&
            o.color_noise_sigma <= 1,
        "color_noise_sigma", "must be in [0, 1] (or < 0: the sensor preset's)",
        o.color_noise_sigma);
  Check(std::isfinite(o.depth_baseline_m) && std::abs(o.depth_baseline_m) < 0.5,
        "depth_baseline_m", "must be in (-0.5, 0.5) metres", o.depth_baseline_m);
  Check(std::isfinite(o.roi_margin_m) && o.roi_margin_m >= 0 && o.roi_margin_m < 0.5,
        "roi_margin_m", "must be in [0, 0.5) metres", o.roi_margin_m);
  Check(std::isfinite(o.roi_radius_m) && o.roi_radius_m > 0 && o.roi_radius_m < 0.5,
        "roi_radius_m", "must be in (0, 0.5) metres", o.roi_radius_m);
  Check(o.roi_min_neighbors >= 0, "roi_min_neighbors", "must be >= 0", o.roi_min_neighbors);
  Check(o.mask_close_px >= 0 && o.mask_close_px <= 64, "mask_close_px", "must be in [0, 64]",
        o.mask_close_px);
}

// Kinect v1 colour at 1280 x 1024: f ~ 1050 px (ROS calibrations); scaled with the width.
CameraIntrinsics ColorIntrinsics(const LearnOptions& o) {
  CameraIntrinsics k;
  k.width = o.color_width;
  k.height = o.color_height;
  k.fx = k.fy = 1050.0 * o.color_width / 1280.0;
  k.cx = 0.5 * (o.color_width - 1);
  k.cy = 0.5 * (o.color_height - 1);
  return k;
}

// The preset's depth intrinsics scaled to depth_width x depth_height.
CameraIntrinsics DepthIntrinsics(const SensorPreset& p, const LearnOptions& o) {
  CameraIntrinsics base;
  base.width = 640;
  base.height = 480;
  base.fx = base.fy = 580;
  base.cx = 319.5;
  base.cy = 239.5;
  if (p.intrinsics) base = *p.intrinsics;
  CameraIntrinsics k;
  k.width = o.depth_width;
  k.height = o.depth_height;
  const double sx = static_cast<double>(o.depth_width) / base.width;
  const double sy = static_cast<double>(o.depth_height) / base.height;
  k.fx = base.fx * sx;
  k.fy = base.fy * sy;
  k.cx = (base.cx + 0.5) * sx - 0.5;
  k.cy = (base.cy + 0.5) * sy - 0.5;
  return k;
}

// Everything shared by all views of one LearnViews call (read-only while workers run).
struct Setup {
  LearnOptions options;
  int obj_id = 0;
  ModelLibrary library;  // the object (a copy of the caller's) and the board
  int board_id = 0;
  BoardGeometry board;
  Eigen::Isometry3d board_from_obj = Eigen::Isometry3d::Identity();
  Eigen::Vector3d obj_box_min_in_board{0, 0, 0}, obj_box_max_in_board{0, 0, 0};
  SensorPreset depth_preset;
  ColorCameraParams color_params;
  CameraSpec rgb, depth;        // world_from_cam fixed: the board turns, not the camera
  std::uint64_t noise_seed = 0;
};

Scene ViewScene(const Setup& s, int view) {
  Scene scene;
  scene.name = "tod_learning_obj_" + std::to_string(s.obj_id) + "_view_" + std::to_string(view);
  const double azimuth = 2.0 * M_PI * view / s.options.views;
  Eigen::Isometry3d world_from_board = Eigen::Isometry3d::Identity();
  world_from_board.linear() = Eigen::AngleAxisd(azimuth, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  ObjectInstance obj;
  obj.obj_id = s.obj_id;
  obj.world_from_obj = world_from_board * s.board_from_obj;
  obj.is_target = true;
  ObjectInstance board;
  board.obj_id = s.board_id;
  board.world_from_obj = world_from_board;
  board.is_target = false;
  scene.instances = {obj, board};
  scene.support.enabled = false;  // the room's floor is far below; the background is grey
  scene.background = Eigen::Vector3f(0.42f, 0.40f, 0.38f);
  // A lab: ceiling light from above and a little behind the camera, plus ambient.
  Light key;
  key.direction = Eigen::Vector3d(-0.35, 0.25, -1.0).normalized();
  key.intensity = 0.62 * s.options.light_scale;
  Light fill;
  fill.direction = Eigen::Vector3d(0.5, -0.6, -0.6).normalized();
  fill.intensity = 0.12 * s.options.light_scale;
  scene.lights = {key, fill};
  scene.ambient = 0.28 * s.options.light_scale;
  scene.cameras = {s.rgb, s.depth};
  return scene;
}

// The depth camera's measured points in the colour camera frame, and the depth map
// registered to the colour image (z-buffered splats of each depth pixel's footprint).
struct Registered {
  std::vector<Eigen::Vector3f> points_in_rgb;
  cv::Mat depth;  // CV_32F, colour size
};

Registered Register(const cv::Mat& depth, const CameraIntrinsics& kd, const CameraIntrinsics& kc,
                    const Eigen::Isometry3d& rgb_from_depth) {
  Registered out;
  out.depth = cv::Mat::zeros(kc.height, kc.width, CV_32F);
  DepthCloudOptions co;
  co.normals = false;
  const OrganizedCloud cloud = DepthToCloud(depth, kd, rgb_from_depth, co);
  out.points_in_rgb.reserve(static_cast<std::size_t>(depth.rows) * depth.cols / 2);
  const double ratio = 0.5 * std::max(kc.fx / kd.fx, kc.fy / kd.fy);
  for (int v = 0; v < depth.rows; ++v) {
    const float* row = depth.ptr<float>(v);
    for (int u = 0; u < depth.cols; ++u) {
      const float z = row[u];
      if (!(z > 0)) continue;
      const Eigen::Vector3f& pc = cloud.Point(u, v);
      if (!(pc.z() > 0)) continue;
      out.points_in_rgb.push_back(pc);
      const Eigen::Vector2d pixel_c = kc.Project(pc.cast<double>());
      const double uc = pixel_c.x(), vc = pixel_c.y();
      const double r = ratio * z / pc.z() + 0.05;  // half footprint in colour pixels
      const int u0 = std::max(0, static_cast<int>(std::ceil(uc - r)));
      const int u1 = std::min(kc.width - 1, static_cast<int>(std::floor(uc + r)));
      const int v0 = std::max(0, static_cast<int>(std::ceil(vc - r)));
      const int v1 = std::min(kc.height - 1, static_cast<int>(std::floor(vc + r)));
      for (int y = v0; y <= v1; ++y) {
        float* drow = out.depth.ptr<float>(y);
        for (int x = u0; x <= u1; ++x) {
          if (drow[x] == 0.f || pc.z() < drow[x]) drow[x] = pc.z();
        }
      }
    }
  }
  return out;
}

double RotationErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const Eigen::Matrix3d d = a.linear().transpose() * b.linear();
  const double c = std::clamp((d.trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  const std::size_t n = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(n), v.end());
  double m = v[n];
  if (v.size() % 2 == 0) {
    m = 0.5 * (m + *std::max_element(v.begin(), v.begin() + static_cast<long>(n)));
  }
  return m;
}

struct ViewResult {
  bool posed = false;
  LearnedView view;
};

// One worker's renderer and sensor (each worker has its own: the renderer's scene is state).
class ViewWorker {
 public:
  explicit ViewWorker(const Setup& s)
      : s_(s), renderer_(s.library), sensor_(renderer_, s.depth_preset) {}

  ViewResult Run(int view) {
    const LearnOptions& o = s_.options;
    renderer_.SetScene(ViewScene(s_, view));
    RenderOptions ro;
    ro.color = true;
    ro.depth = false;
    ro.ground_truth = true;
    ro.threads = 1;
    Frame f = renderer_.Render(s_.rgb, ro);
    RenderOptions rd;
    rd.color = false;
    rd.depth = true;
    rd.ground_truth = false;
    rd.threads = 1;
    SensorFrame sf = sensor_.Capture(s_.depth, rd, s_.noise_seed, view);

    ViewResult r;
    LearnedView& v = r.view;
    v.obj_id = s_.obj_id;
    v.view_index = view;
    v.intrinsics = s_.rgb.intrinsics;
    v.color = s_.color_params.mode == ColorCameraParams::Mode::kNone
                  ? f.image.color
                  : SimulateColorCamera(
                        f.image.color, s_.color_params, s_.noise_seed, view,
                        HashKey({SensorIdOf(s_.rgb.name),
                                 static_cast<std::uint64_t>(SensorStream::kColor)}));
    v.cam_from_obj_exact = f.gt.instances.at(0).cam_from_obj;
    const Eigen::Isometry3d cam_from_board_exact = f.gt.instances.at(1).cam_from_obj;
    const CameraIntrinsics kd = sensor_.EffectiveCamera(s_.depth).intrinsics;
    const Eigen::Isometry3d rgb_from_depth =
        s_.rgb.world_from_cam.inverse() * s_.depth.world_from_cam;
    Registered reg = Register(sf.frame.image.depth, kd, s_.rgb.intrinsics, rgb_from_depth);
    v.depth = reg.depth;

    Eigen::Isometry3d cam_from_board = cam_from_board_exact;
    if (o.poses == LearnPoses::kFiducials) {
      tod_learning::FiducialOptions fo;
      fo.dithered_fallback = o.dithered_fallback;
      const tod_learning::FiducialResult fr =
          tod_learning::EstimateBoardPose(v.color, s_.rgb.intrinsics, s_.board, fo);
      if (!fr.found) return r;  // dropped
      cam_from_board = fr.cam_from_board;
      v.fallback_used = fr.fallback_used;
    }
    v.cam_from_obj = o.poses == LearnPoses::kGroundTruth ? v.cam_from_obj_exact
                                                         : cam_from_board * s_.board_from_obj;

    tod_learning::RoiOptions roi;
    roi.box_min = s_.obj_box_min_in_board - Eigen::Vector3d::Constant(o.roi_margin_m);
    roi.box_max = s_.obj_box_max_in_board + Eigen::Vector3d::Constant(o.roi_margin_m);
    // Above the board only: the board's own points (and its noise) stay out.
    roi.box_min.z() = std::max(roi.box_min.z(), o.roi_above_board_m);
    roi.radius_m = o.roi_radius_m;
    roi.min_neighbors = o.roi_min_neighbors;
    roi.close_px = o.mask_close_px;
    v.mask = tod_learning::RegionOfInterestMask(reg.points_in_rgb, cam_from_board,
                                                s_.rgb.intrinsics, roi);
    r.posed = true;
    return r;
  }

 private:
  const Setup& s_;
  Renderer renderer_;
  SensorSimulator sensor_;
};

std::unique_ptr<Setup> MakeSetup(const ModelLibrary& library, int obj_id,
                                 const LearnOptions& options) {
  Validate(options);
  if (!library.Contains(obj_id)) {
    throw std::invalid_argument("LearnViews: unknown model id " + std::to_string(obj_id));
  }
  auto s = std::make_unique<Setup>();
  s->options = options;
  s->obj_id = obj_id;
  const std::shared_ptr<const Model> model = library.Get(obj_id);
  s->board = tod_learning::DefaultBoard();
  s->board_id = obj_id == 999999 ? 999998 : 999999;
  const std::string board_name = model->name == "tod_learning_board" ? "tod_learning_board_2"
                                                                     : "tod_learning_board";
  s->library.Add(Model(*model));
  s->library.Add(tod_learning::MakeBoardModel(s->board, s->board_id, board_name));
  s->board_from_obj = tod_learning::PlaceObjectOnBoard(*model);
  // The object's bounding box in the board frame (axis-aligned: the placement turns
  // about z by a multiple of 90 degrees).
  Eigen::AlignedBox3d box;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d c(k & 1 ? model->info.size.x() : 0, k & 2 ? model->info.size.y() : 0,
                            k & 4 ? model->info.size.z() : 0);
    box.extend(s->board_from_obj * (model->info.min + c));
  }
  s->obj_box_min_in_board = box.min();
  s->obj_box_max_in_board = box.max();

  s->depth_preset = LoadSensorPreset("kinect_v1");
  s->depth_preset.intrinsics = DepthIntrinsics(s->depth_preset, options);
  if (options.color_noise_sigma >= 0) {
    s->color_params.mode = options.color_noise_sigma > 0 ? ColorCameraParams::Mode::kGaussian
                                                         : ColorCameraParams::Mode::kNone;
    s->color_params.gaussian_sigma = options.color_noise_sigma;
  } else if (s->depth_preset.color) {
    s->color_params = *s->depth_preset.color;
  }

  // The camera: fixed, looking at the board centre; the board turns under it.
  const Eigen::Vector3d eye =
      EyeFromSpherical(Eigen::Vector3d::Zero(), options.distance_m, options.elevation_deg, 0.0);
  s->rgb.name = "rgb";
  s->rgb.sensor = "ideal";
  s->rgb.intrinsics = ColorIntrinsics(options);
  s->rgb.world_from_cam = LookAt(eye, Eigen::Vector3d::Zero());
  s->rgb.min_depth_m = 0.05;
  s->rgb.max_depth_m = 10;
  s->depth.name = "depth";
  s->depth.sensor = "kinect_v1";
  s->depth.intrinsics = *s->depth_preset.intrinsics;
  // As on the Kinect (assets/scenes/kinect_rig_example.json, rgb cam_from_rig t =
  // (-0.025, 0, 0)): the depth camera is the colour camera shifted by
  // -depth_baseline_m along the colour camera's x axis, same orientation.
  Eigen::Isometry3d rgb_from_depth = Eigen::Isometry3d::Identity();
  rgb_from_depth.translation() = Eigen::Vector3d(-options.depth_baseline_m, 0, 0);
  s->depth.world_from_cam = s->rgb.world_from_cam * rgb_from_depth;
  s->noise_seed = HashKey({options.seed, 0x70D1EA4Aull, static_cast<std::uint64_t>(obj_id)});
  return s;
}

std::vector<LearnedView> RunViews(const Setup& s, LearnStats* stats) {
  const auto t0 = std::chrono::steady_clock::now();
  const int n = s.options.views;
  std::vector<ViewResult> results(static_cast<std::size_t>(n));
  std::vector<std::unique_ptr<ViewWorker>> workers(ParallelWorkers(n, s.options.threads));
  ParallelForWorkers(n, s.options.threads, [&](std::size_t w, std::size_t i) {
    if (!workers[w]) workers[w] = std::make_unique<ViewWorker>(s);
    results[i] = workers[w]->Run(static_cast<int>(i));
  });

  std::vector<LearnedView> out;
  LearnStats st;
  std::vector<double> terr, rerr;
  for (ViewResult& r : results) {
    ++st.views_rendered;
    if (!r.posed) {
      ++st.views_failed;
      continue;
    }
    ++st.views_posed;
    if (r.view.fallback_used) ++st.views_fallback;
    terr.push_back((r.view.cam_from_obj.translation() - r.view.cam_from_obj_exact.translation()).norm());
    rerr.push_back(RotationErrorDeg(r.view.cam_from_obj, r.view.cam_from_obj_exact));
    out.push_back(std::move(r.view));
  }
  st.median_translation_error_m = Median(terr);
  st.median_rotation_error_deg = Median(rerr);
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (stats) *stats = st;
  return out;
}

}  // namespace

std::vector<LearnedView> LearnViews(const ModelLibrary& library, int obj_id,
                                    const LearnOptions& options, LearnStats* stats) {
  const std::unique_ptr<Setup> s = MakeSetup(library, obj_id, options);
  return RunViews(*s, stats);
}

}  // namespace testbed
