// Pose error functions (eval/pose_error.h).
#include "eval/pose_error.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "scenes/scene.h"
#include "sim/renderer.h"

namespace testbed {

// ------------------------------------------------------------------------ symmetries

std::vector<Eigen::Isometry3d> SymmetryTransformations(const ModelInfo& info,
                                                       double max_sym_disc_step) {
  std::vector<Eigen::Isometry3d> disc;
  disc.push_back(Eigen::Isometry3d::Identity());
  for (const Eigen::Isometry3d& s : info.symmetries_discrete) disc.push_back(s);

  std::vector<Eigen::Isometry3d> cont;
  for (const ContinuousSymmetry& c : info.symmetries_continuous) {
    const int n = static_cast<int>(std::ceil(M_PI / max_sym_disc_step));
    const double step = 2.0 * M_PI / n;
    const Eigen::Vector3d axis = c.axis.normalized();
    for (int i = 0; i < n; ++i) {
      Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
      const Eigen::Matrix3d R = Eigen::AngleAxisd(i * step, axis).toRotationMatrix();
      t.linear() = R;
      t.translation() = -R * c.offset + c.offset;
      cont.push_back(t);
    }
  }
  if (cont.empty()) return disc;
  std::vector<Eigen::Isometry3d> out;
  out.reserve(disc.size() * cont.size());
  for (const Eigen::Isometry3d& d : disc) {
    for (const Eigen::Isometry3d& c : cont) {
      Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
      t.linear() = c.linear() * d.linear();
      t.translation() = c.linear() * d.translation() + c.translation();
      out.push_back(t);
    }
  }
  return out;
}

// ---------------------------------------------------------------------- ModelPoints

// Implicit balanced k-d tree: node = index range [lo, hi), pivot at mid = (lo + hi) / 2,
// split dimension dim[mid]; points reordered in `pts`.
struct ModelPoints::KdTree {
  std::vector<Eigen::Vector3d> pts;
  std::vector<std::uint8_t> dim;

  void Build(int lo, int hi) {
    if (hi - lo <= 1) {
      if (hi - lo == 1) dim[lo] = 0;
      return;
    }
    Eigen::Vector3d mn = pts[lo], mx = pts[lo];
    for (int i = lo + 1; i < hi; ++i) {
      mn = mn.cwiseMin(pts[i]);
      mx = mx.cwiseMax(pts[i]);
    }
    int d = 0;
    (mx - mn).maxCoeff(&d);
    const int mid = (lo + hi) / 2;
    std::nth_element(pts.begin() + lo, pts.begin() + mid, pts.begin() + hi,
                     [d](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return a[d] < b[d]; });
    dim[mid] = static_cast<std::uint8_t>(d);
    Build(lo, mid);
    Build(mid + 1, hi);
  }

  void Query(int lo, int hi, const Eigen::Vector3d& q, double* best) const {
    if (hi <= lo) return;
    const int mid = (lo + hi) / 2;
    const Eigen::Vector3d& p = pts[mid];
    const double d2 = (p - q).squaredNorm();
    if (d2 < *best) *best = d2;
    if (hi - lo == 1) return;
    const int d = dim[mid];
    const double diff = q[d] - p[d];
    if (diff < 0) {
      Query(lo, mid, q, best);
      if (diff * diff < *best) Query(mid + 1, hi, q, best);
    } else {
      Query(mid + 1, hi, q, best);
      if (diff * diff < *best) Query(lo, mid, q, best);
    }
  }
};

ModelPoints ModelPoints::FromPoints(std::vector<Eigen::Vector3d> points, const ModelInfo& info,
                                    int obj_id, double max_sym_disc_step) {
  if (points.empty()) {
    throw std::invalid_argument("ModelPoints: model " + std::to_string(obj_id) +
                                " has no vertices");
  }
  ModelPoints m;
  m.obj_id = obj_id;
  // Drop exact duplicates (seam splitting), deterministically.
  std::sort(points.begin(), points.end(), [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  });
  points.erase(std::unique(points.begin(), points.end()), points.end());
  m.box = Eigen::AlignedBox3d();
  for (const Eigen::Vector3d& p : points) m.box.extend(p);
  const Eigen::Vector3d c = m.box.center();
  std::stable_sort(points.begin(), points.end(),
                   [&c](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
                     return (a - c).squaredNorm() > (b - c).squaredNorm();
                   });
  m.points = std::move(points);
  m.diameter = info.diameter;
  if (!(m.diameter > 0)) {
    double d2 = 0;
    for (std::size_t i = 0; i < m.points.size(); ++i) {
      for (std::size_t j = i + 1; j < m.points.size(); ++j) {
        d2 = std::max(d2, (m.points[i] - m.points[j]).squaredNorm());
      }
    }
    m.diameter = std::sqrt(d2);
  }
  m.symmetries = SymmetryTransformations(info, max_sym_disc_step);
  auto tree = std::make_shared<KdTree>();
  tree->pts = m.points;
  tree->dim.assign(tree->pts.size(), 0);
  tree->Build(0, static_cast<int>(tree->pts.size()));
  m.kdtree = std::move(tree);
  return m;
}

ModelPoints ModelPoints::FromMesh(const Mesh& mesh, const ModelInfo& info, int obj_id,
                                  double max_sym_disc_step) {
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(mesh.positions.size());
  for (const Eigen::Vector3f& p : mesh.positions) pts.push_back(p.cast<double>());
  ModelInfo mi = info;
  if (!(mi.diameter > 0)) mi.diameter = ComputeModelInfo(mesh).diameter;
  return FromPoints(std::move(pts), mi, obj_id, max_sym_disc_step);
}

double ModelPoints::NearestSquaredDistance(const Eigen::Vector3d& p_obj) const {
  double best = std::numeric_limits<double>::infinity();
  kdtree->Query(0, static_cast<int>(kdtree->pts.size()), p_obj, &best);
  return best;
}

// ------------------------------------------------------------------- simple errors

double RotationError(const Eigen::Isometry3d& est, const Eigen::Isometry3d& gt) {
  const double c = 0.5 * ((est.linear().transpose() * gt.linear()).trace() - 1.0);
  return std::acos(std::min(1.0, std::max(-1.0, c)));
}

double TranslationError(const Eigen::Isometry3d& est, const Eigen::Isometry3d& gt) {
  return (est.translation() - gt.translation()).norm();
}

double Add(const Eigen::Isometry3d& est, const Eigen::Isometry3d& gt, const ModelPoints& model) {
  const Eigen::Matrix3d A = est.linear() - gt.linear();
  const Eigen::Vector3d b = est.translation() - gt.translation();
  double sum = 0;
  for (const Eigen::Vector3d& p : model.points) sum += (A * p + b).norm();
  return sum / static_cast<double>(model.points.size());
}

double AddS(const Eigen::Isometry3d& est, const Eigen::Isometry3d& gt, const ModelPoints& model) {
  // Nearest T_est q to T_gt p  <=>  nearest q to T_est^-1 T_gt p (rigid maps keep distances).
  const Eigen::Isometry3d est_inv_gt = est.inverse() * gt;
  double sum = 0;
  for (const Eigen::Vector3d& p : model.points) {
    sum += std::sqrt(model.NearestSquaredDistance(est_inv_gt * p));
  }
  return sum / static_cast<double>(model.points.size());
}

namespace {

// Symmetry indices, the one whose rotation brings R_gt closest to R_est first (a good
// first bound makes the bounded max searches of the others stop after a few points).
std::vector<int> SymmetryOrder(const Eigen::Isometry3d& est, const Eigen::Isometry3d& gt,
                               const ModelPoints& model) {
  const int n = static_cast<int>(model.symmetries.size());
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  const Eigen::Matrix3d M = est.linear().transpose() * gt.linear();
  int best = 0;
  double best_tr = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    const double tr = (M * model.symmetries[i].linear()).trace();
    if (tr > best_tr) {
      best_tr = tr;
      best = i;
    }
  }
  std::swap(order[0], order[best]);
  return order;
}

}  // namespace

double Mssd(const Eigen::Isometry3d& est, const Eigen::Isometry3d& gt, const ModelPoints& model) {
  double best_sq = std::numeric_limits<double>::infinity();
  for (int s : SymmetryOrder(est, gt, model)) {
    const Eigen::Isometry3d& sym = model.symmetries[s];
    const Eigen::Matrix3d R_gs = gt.linear() * sym.linear();
    const Eigen::Vector3d t_gs = gt.linear() * sym.translation() + gt.translation();
    const Eigen::Matrix3d A = est.linear() - R_gs;
    const Eigen::Vector3d b = est.translation() - t_gs;
    double mx = 0;
    bool beaten = false;
    for (const Eigen::Vector3d& p : model.points) {
      const double d2 = (A * p + b).squaredNorm();
      if (d2 > mx) {
        mx = d2;
        if (mx >= best_sq) {
          beaten = true;
          break;
        }
      }
    }
    if (!beaten) best_sq = mx;
  }
  return std::sqrt(best_sq);
}

double Mspd(const Eigen::Isometry3d& est, const Eigen::Isometry3d& gt, const Eigen::Matrix3d& K,
            const ModelPoints& model) {
  const Eigen::Matrix3d KR_e = K * est.linear();
  const Eigen::Vector3d Kt_e = K * est.translation();
  std::vector<Eigen::Vector2d> proj_est(model.points.size());
  for (std::size_t i = 0; i < model.points.size(); ++i) {
    const Eigen::Vector3d h = KR_e * model.points[i] + Kt_e;
    proj_est[i] = h.head<2>() / h.z();
  }
  double best_sq = std::numeric_limits<double>::infinity();
  for (int s : SymmetryOrder(est, gt, model)) {
    const Eigen::Isometry3d& sym = model.symmetries[s];
    const Eigen::Matrix3d KR = K * (gt.linear() * sym.linear());
    const Eigen::Vector3d Kt = K * (gt.linear() * sym.translation() + gt.translation());
    double mx = 0;
    bool beaten = false;
    for (std::size_t i = 0; i < model.points.size(); ++i) {
      const Eigen::Vector3d h = KR * model.points[i] + Kt;
      const double d2 = (proj_est[i] - h.head<2>() / h.z()).squaredNorm();
      if (d2 > mx || std::isnan(d2)) {
        mx = std::isnan(d2) ? std::numeric_limits<double>::infinity() : d2;
        if (mx >= best_sq) {
          beaten = true;
          break;
        }
      }
    }
    if (!beaten) best_sq = mx;
  }
  return std::sqrt(best_sq);
}

// ------------------------------------------------------------------------------ VSD

std::vector<double> VsdOptions::DefaultVsdTaus() {
  std::vector<double> t;
  for (int i = 0; i < 10; ++i) t.push_back(0.05 + i * 0.05);
  return t;
}

bool VsdOptions::IsValid(std::string* error) const {
  std::ostringstream os;
  if (!(delta >= 0) || !std::isfinite(delta)) {
    os << "VsdOptions.delta = " << delta << ": must be a finite number >= 0";
  } else if (taus.empty()) {
    os << "VsdOptions.taus: must not be empty";
  } else {
    for (std::size_t i = 0; i < taus.size(); ++i) {
      if (!(taus[i] > 0) || !std::isfinite(taus[i])) {
        os << "VsdOptions.taus[" << i << "] = " << taus[i] << ": must be finite and > 0";
        break;
      }
    }
  }
  if (os.str().empty()) return true;
  if (error) *error = os.str();
  return false;
}

cv::Rect SilhouetteBounds(const Eigen::Isometry3d& cam_from_obj, const ModelPoints& model,
                          const Eigen::Matrix3d& K, int width, int height) {
  const cv::Rect full(0, 0, width, height);
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0;
  double x1 = -x0, y1 = -x0;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner = model.box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(c));
    const Eigen::Vector3d h = K * (cam_from_obj * corner);
    if (!(h.z() > 1e-9)) return full;
    const double u = h.x() / h.z(), v = h.y() / h.z();
    x0 = std::min(x0, u);
    x1 = std::max(x1, u);
    y0 = std::min(y0, v);
    y1 = std::max(y1, v);
  }
  const double lim = 1e7;  // keep the int conversion defined
  const int ix0 = static_cast<int>(std::floor(std::max(-lim, x0))) - 1;
  const int iy0 = static_cast<int>(std::floor(std::max(-lim, y0))) - 1;
  const int ix1 = static_cast<int>(std::ceil(std::min(lim, x1))) + 2;
  const int iy1 = static_cast<int>(std::ceil(std::min(lim, y1))) + 2;
  const int cx0 = std::max(0, ix0), cy0 = std::max(0, iy0);
  const int cx1 = std::min(width, ix1), cy1 = std::min(height, iy1);
  if (cx1 <= cx0 || cy1 <= cy0) return cv::Rect();
  return cv::Rect(cx0, cy0, cx1 - cx0, cy1 - cy0);
}

bool OverlappingSphereProjections(double radius, const Eigen::Vector3d& p1,
                                  const Eigen::Vector3d& p2) {
  if (p1.z() == 0 || p2.z() == 0) return false;
  const Eigen::Vector2d q1 = p1.head<2>() / p1.z(), q2 = p2.head<2>() / p2.z();
  return (q1 - q2).norm() < radius * (1.0 / p1.z() + 1.0 / p2.z());
}

namespace {

cv::Mat RenderChecked(const DepthRenderFn& render, const DepthRenderRequest& req) {
  cv::Mat d = render(req);
  if (d.type() != CV_32F || d.rows != req.roi.height || d.cols != req.roi.width) {
    std::ostringstream os;
    os << "Vsd: the depth renderer returned a " << d.cols << "x" << d.rows << " image of type "
       << d.type() << ", expected CV_32F " << req.roi.width << "x" << req.roi.height;
    throw std::logic_error(os.str());
  }
  return d;
}

}  // namespace

std::vector<double> VsdWithGtDepth(const Eigen::Isometry3d& est, const cv::Mat& gt_depth_roi,
                                   const cv::Rect& gt_roi, const ModelPoints& model,
                                   const cv::Mat& depth_test, const Eigen::Matrix3d& K,
                                   const DepthRenderFn& render, const VsdOptions& options) {
  const int W = depth_test.cols, H = depth_test.rows;
  if (depth_test.type() != CV_32F) throw std::invalid_argument("Vsd: test depth must be CV_32F");
  if (!gt_roi.empty() && (gt_depth_roi.type() != CV_32F || gt_depth_roi.size() != gt_roi.size() ||
                          (gt_roi & cv::Rect(0, 0, W, H)) != gt_roi)) {
    throw std::invalid_argument("Vsd: GT depth must be CV_32F of its roi's size, roi inside the image");
  }
  const std::size_t n_tau = options.taus.size();
  const std::vector<double> all_ones(n_tau, 1.0);
  const cv::Rect gt_rect = gt_roi;
  const cv::Rect est_rect = SilhouetteBounds(est, model, K, W, H);
  cv::Mat est_depth;
  if (!est_rect.empty()) {
    DepthRenderRequest req;
    req.obj_id = model.obj_id;
    req.cam_from_obj = est;
    req.K = K;
    req.width = W;
    req.height = H;
    req.roi = est_rect;
    est_depth = RenderChecked(render, req);
  }
  const cv::Rect rect = gt_rect | est_rect;
  if (rect.empty()) return all_ones;

  const double fx = K(0, 0), fy = K(1, 1), cx = K(0, 2), cy = K(1, 2);
  const double delta = options.delta;
  long union_count = 0, inter_count = 0;
  std::vector<double> dists;
  for (int y = rect.y; y < rect.y + rect.height; ++y) {
    const float* t = depth_test.ptr<float>(y);
    const bool in_gt_row = !gt_rect.empty() && y >= gt_rect.y && y < gt_rect.y + gt_rect.height;
    const float* g = in_gt_row ? gt_depth_roi.ptr<float>(y - gt_rect.y) : nullptr;
    const bool in_est_row = !est_rect.empty() && y >= est_rect.y && y < est_rect.y + est_rect.height;
    const float* e = in_est_row ? est_depth.ptr<float>(y - est_rect.y) : nullptr;
    const double ry = (y - cy) / fy;
    for (int x = rect.x; x < rect.x + rect.width; ++x) {
      const float zg = (g && x >= gt_rect.x && x < gt_rect.x + gt_rect.width) ? g[x - gt_rect.x] : 0.0f;
      const float ze = (e && x >= est_rect.x && x < est_rect.x + est_rect.width) ? e[x - est_rect.x] : 0.0f;
      if (!(zg > 0) && !(ze > 0)) continue;
      const double rx = (x - cx) / fx;
      const double f = std::sqrt(rx * rx + ry * ry + 1.0);
      const double dt = t[x] * f, dg = zg * f, de = ze * f;
      const bool test_missing = t[x] == 0;
      const bool vg = zg > 0 && (test_missing || dg - dt <= delta);
      const bool ve = ze > 0 && (test_missing || de - dt <= delta || vg);
      if (vg || ve) ++union_count;
      if (vg && ve) {
        ++inter_count;
        double d = std::abs(dg - de);
        if (options.normalized_by_diameter) d /= model.diameter;
        dists.push_back(d);
      }
    }
  }
  if (union_count == 0) return all_ones;
  const long comp = union_count - inter_count;
  std::vector<double> errors;
  errors.reserve(n_tau);
  for (double tau : options.taus) {
    double cost = 0;
    if (options.cost == VsdOptions::Cost::kStep) {
      for (double d : dists) cost += d >= tau ? 1.0 : 0.0;
    } else {
      for (double d : dists) cost += std::min(1.0, d / tau);
    }
    errors.push_back((cost + static_cast<double>(comp)) / static_cast<double>(union_count));
  }
  return errors;
}

std::vector<double> Vsd(const Eigen::Isometry3d& est, const Eigen::Isometry3d& gt,
                        const ModelPoints& model, const cv::Mat& depth_test,
                        const Eigen::Matrix3d& K, const DepthRenderFn& render,
                        const VsdOptions& options) {
  cv::Mat gt_depth;
  const cv::Rect r = SilhouetteBounds(gt, model, K, depth_test.cols, depth_test.rows);
  if (!r.empty()) {
    DepthRenderRequest req;
    req.obj_id = model.obj_id;
    req.cam_from_obj = gt;
    req.K = K;
    req.width = depth_test.cols;
    req.height = depth_test.rows;
    req.roi = r;
    gt_depth = RenderChecked(render, req);
  }
  return VsdWithGtDepth(est, gt_depth, r, model, depth_test, K, render, options);
}

// --------------------------------------------------------------- ObjectDepthRenderer

ObjectDepthRenderer::ObjectDepthRenderer(const ModelLibrary& library)
    : renderer_(std::make_unique<Renderer>(library)) {}

ObjectDepthRenderer::~ObjectDepthRenderer() = default;

cv::Mat ObjectDepthRenderer::Render(const DepthRenderRequest& request) {
  const auto t0 = std::chrono::steady_clock::now();
  Scene scene;
  scene.name = "vsd";
  scene.support.enabled = false;
  scene.lights.clear();
  ObjectInstance inst;
  inst.obj_id = request.obj_id;
  inst.world_from_obj = request.cam_from_obj;  // world = camera frame
  scene.instances.push_back(inst);
  renderer_->SetScene(scene);
  CameraSpec cam;
  cam.name = "vsd";
  cam.intrinsics.width = request.roi.width;
  cam.intrinsics.height = request.roi.height;
  cam.intrinsics.fx = request.K(0, 0);
  cam.intrinsics.fy = request.K(1, 1);
  cam.intrinsics.cx = request.K(0, 2) - request.roi.x;
  cam.intrinsics.cy = request.K(1, 2) - request.roi.y;
  cam.world_from_cam = Eigen::Isometry3d::Identity();
  cam.min_depth_m = 1e-6;
  cam.max_depth_m = 1e6;
  RenderOptions opt;
  opt.color = false;
  opt.depth = true;
  opt.ground_truth = false;
  opt.threads = 1;  // callers parallelise over images
  cv::Mat depth = renderer_->Render(cam, opt).image.depth;
  seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return depth;
}

}  // namespace testbed
