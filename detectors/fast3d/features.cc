#include "detectors/fast3d/features.h"

#include <algorithm>
#include <chrono>
#include <cfloat>
#include <cmath>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <opencv2/core/hal/hal.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <pcl/common/centroid.h>
#include <pcl/console/print.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/ransac.h>
#include <pcl/sample_consensus/sac_model_plane.h>

namespace testbed::fast3d {

namespace {

double Seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

cv::Mat Gray(const SensorImage& image) {
  if (image.color.empty() || image.depth.empty())
    throw std::invalid_argument("fast3d: a capture needs colour and depth (camera '" + image.camera + "')");
  if (image.color.size() != image.depth.size())
    throw std::invalid_argument("fast3d: colour and depth of camera '" + image.camera + "' differ in size");
  cv::Mat gray;
  cv::cvtColor(image.color, gray, cv::COLOR_BGR2GRAY);
  return gray;
}

// PCL's plane model without its message on collinear samples: on a pixel grid three
// collinear points are an ordinary draw (RANSAC draws again), and PCL printed it as an
// error about a hundred times per experiment. The same test as PCL 1.13's.
class QuietPlaneModel : public pcl::SampleConsensusModelPlane<pcl::PointXYZ> {
 public:
  using pcl::SampleConsensusModelPlane<pcl::PointXYZ>::SampleConsensusModelPlane;

 protected:
  bool isSampleGood(const pcl::Indices& samples) const override {
    if (samples.size() != sample_size_) return false;
    const auto p0 = (*input_)[samples[0]].getVector3fMap();
    const auto p1 = (*input_)[samples[1]].getVector3fMap();
    const auto p2 = (*input_)[samples[2]].getVector3fMap();
    return (p1 - p0).cross(p2 - p0).stableNorm() >= Eigen::NumTraits<float>::dummy_precision();
  }
};

}  // namespace

bool DiagonalsUniform(const cv::Mat& depth, int u, int v, int omega_px, double rho_m, double tau) {
  const float d0 = depth.at<float>(v, u);
  if (!(d0 > 0)) return false;
  const int h = omega_px / 2;
  int failing = 0;
  for (int t = -h; t <= h; ++t) {
    if (t == 0) continue;
    for (int s : {1, -1}) {
      const int x = u + t, y = v + s * t;
      if (x < 0 || y < 0 || x >= depth.cols || y >= depth.rows) {
        ++failing;
        continue;
      }
      const float d = depth.at<float>(y, x);
      failing += !(d > 0) || std::abs(d - d0) > rho_m;
    }
  }
  return static_cast<double>(failing) / (2.0 * omega_px + 1.0) < tau;
}

std::vector<cv::KeyPoint> DetectFast3d(const cv::Mat& gray, const cv::Mat& depth, const Fast3dOptions& o,
                                       int* fast_points) {
  std::vector<cv::KeyPoint> fast;
  cv::FAST(gray, fast, o.fast_threshold, true);
  if (fast_points) *fast_points = static_cast<int>(fast.size());
  std::vector<cv::KeyPoint> kept;
  for (cv::KeyPoint kp : fast) {
    const int u = cvRound(kp.pt.x), v = cvRound(kp.pt.y);
    const float d = depth.at<float>(v, u);
    if (!(d > 0)) continue;
    const int omega = o.depth_scale.NeighbourhoodPx(1000.0 * d, o.omega0_px, o.depth0_mm);
    if (omega < 3) continue;
    if (!DiagonalsUniform(depth, u, v, omega, 1e-3 * o.rho_mm, o.tau)) continue;
    kp.size = static_cast<float>(omega);
    kept.push_back(kp);
  }
  return kept;
}

bool FitNeighbourhoodPlane(const OrganizedCloud& cloud, const CameraIntrinsics& k, const cv::Point2f& pixel,
                           int omega_px, const Fast3dOptions& o, PlanarNeighbourhood* out) {
  // Other PCL errors stay on (QuietPlaneModel silences only the collinear samples).
  static const bool quiet = (pcl::console::setVerbosityLevel(pcl::console::L_ERROR), true);
  (void)quiet;
  const int u0 = cvRound(pixel.x), v0 = cvRound(pixel.y), h = omega_px / 2;
  const int stride = std::max(1, static_cast<int>(std::ceil(omega_px / std::sqrt(double(o.max_plane_points)))));
  pcl::PointCloud<pcl::PointXYZ>::Ptr pts(new pcl::PointCloud<pcl::PointXYZ>);
  for (int v = std::max(0, v0 - h); v <= std::min(cloud.height - 1, v0 + h); v += stride)
    for (int u = std::max(0, u0 - h); u <= std::min(cloud.width - 1, u0 + h); u += stride)
      if (cloud.Valid(u, v)) {
        const Eigen::Vector3f& p = cloud.Point(u, v);
        pts->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      }
  if (pts->size() < 10) return false;
  pcl::SampleConsensusModelPlane<pcl::PointXYZ>::Ptr model(new QuietPlaneModel(pts));
  pcl::RandomSampleConsensus<pcl::PointXYZ> ransac(model, o.plane_inlier_m);
  ransac.setMaxIterations(o.plane_iterations);
  if (!ransac.computeModel()) return false;
  pcl::Indices inliers;
  ransac.getInliers(inliers);
  if (inliers.size() < 6) return false;
  Eigen::Matrix3f cov = Eigen::Matrix3f::Zero();
  Eigen::Vector4f centroid = Eigen::Vector4f::Zero();
  pcl::computeMeanAndCovarianceMatrix(*pts, inliers, cov, centroid);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> es(cov);
  Eigen::Vector3d n = es.eigenvectors().col(0).cast<double>().normalized();
  const Eigen::Vector3d c = centroid.head<3>().cast<double>();
  if (n.dot(c) > 0) n = -n;  // towards the camera
  const Eigen::Vector3d ray = k.Ray(Eigen::Vector2d(pixel.x, pixel.y));
  const double denom = n.dot(ray);
  if (std::abs(denom) < 0.1 * ray.norm()) return false;  // grazing: no stable patch
  out->centre = (n.dot(c) / denom) * ray;
  out->normal = n;
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX();
  Eigen::Vector3d au = x - x.dot(n) * n;
  if (au.norm() < 1e-6) return false;
  out->axis_u = au.normalized();
  out->axis_v = out->axis_u.cross(n);
  out->side_m = 1e-3 * o.omega0_px * o.depth_scale.MmPerPixel(o.depth0_mm);
  out->inliers = static_cast<int>(inliers.size());
  return out->centre.z() > 0;
}

cv::Mat RectifiedPatch(const cv::Mat& gray, const CameraIntrinsics& k, const PlanarNeighbourhood& n, int patch_px) {
  const int big = 2 * patch_px;  // warp oversampled, then area-resized ("re-dimensioned")
  const double hs = 0.5 * n.side_m;
  const int su[4] = {-1, 1, 1, -1}, sv[4] = {-1, -1, 1, 1};
  std::vector<cv::Point2f> in_patch, in_image;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d p = n.centre + hs * (su[i] * n.axis_u + sv[i] * n.axis_v);
    if (!(p.z() > 0)) return cv::Mat();
    const Eigen::Vector2d px = k.Project(p);
    in_image.emplace_back(static_cast<float>(px.x()), static_cast<float>(px.y()));
    in_patch.emplace_back(su[i] < 0 ? -0.5f : big - 0.5f, sv[i] < 0 ? -0.5f : big - 0.5f);
  }
  const cv::Mat patch_to_image = cv::getPerspectiveTransform(in_patch, in_image);
  cv::Mat warped, patch;
  cv::warpPerspective(gray, warped, patch_to_image, cv::Size(big, big), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                      cv::BORDER_REPLICATE);
  cv::resize(warped, patch, cv::Size(patch_px, patch_px), 0, 0, cv::INTER_AREA);
  return patch;
}

namespace {

// Lowe's descriptor (4 x 4 cells x 8 orientations) of the keypoint at integer pixel `c` of
// the blurred float image, orientation 0, scale `scl` (OpenCV's size / 2), written as
// OpenCV 4.6's calcSIFTDescriptor writes it: samples within the rotated 4 x 4 window,
// trilinear votes of gradient magnitude x Gaussian weight (sigma = half the window), L2
// normalisation, clipping at 0.2, renormalisation to 512, rounding to 0..255.
void SiftDescriptorAt(const cv::Mat& img, cv::Point c, float scl, float* out) {
  constexpr int d = 4, n = 8;
  const float hist_width = 3.0f * scl;
  // OpenCV scans the window's circumscribed radius; only |i|, |j| < (d / 2 + 0.5) x width can
  // pass the bin test below, so the scan stops there (the same samples).
  const int radius = std::min(cvRound(hist_width * 1.4142135623730951f * (d + 1) * 0.5f),
                              static_cast<int>(std::ceil((d / 2 + 0.5f) * hist_width)));
  const float inv_width = 1.0f / hist_width, exp_scale = -1.0f / (d * d * 0.5f), bins_per_deg = n / 360.f;
  std::vector<float> gx, gy, rbin, cbin, w;
  const int cap = (2 * radius + 1) * (2 * radius + 1);
  gx.reserve(cap); gy.reserve(cap); rbin.reserve(cap); cbin.reserve(cap); w.reserve(cap);
  for (int i = -radius; i <= radius; ++i)
    for (int j = -radius; j <= radius; ++j) {
      const float c_rot = j * inv_width, r_rot = i * inv_width;
      const float rb = r_rot + d / 2 - 0.5f, cb = c_rot + d / 2 - 0.5f;
      const int r = c.y + i, col = c.x + j;
      if (rb > -1 && rb < d && cb > -1 && cb < d && r > 0 && r < img.rows - 1 && col > 0 && col < img.cols - 1) {
        gx.push_back(img.at<float>(r, col + 1) - img.at<float>(r, col - 1));
        gy.push_back(img.at<float>(r - 1, col) - img.at<float>(r + 1, col));
        rbin.push_back(rb);
        cbin.push_back(cb);
        w.push_back((c_rot * c_rot + r_rot * r_rot) * exp_scale);
      }
    }
  const int len = static_cast<int>(gx.size());
  std::vector<float> ori(len), mag(len);
  cv::hal::fastAtan2(gy.data(), gx.data(), ori.data(), len, true);
  cv::hal::magnitude32f(gx.data(), gy.data(), mag.data(), len);
  cv::hal::exp32f(w.data(), w.data(), len);
  float hist[(d + 2) * (d + 2) * (n + 2)] = {};
  for (int k = 0; k < len; ++k) {
    float rb = rbin[k], cb = cbin[k], ob = ori[k] * bins_per_deg;
    const float m = mag[k] * w[k];
    const int r0 = cvFloor(rb), c0 = cvFloor(cb);
    int o0 = cvFloor(ob);
    rb -= r0;
    cb -= c0;
    ob -= o0;
    if (o0 < 0) o0 += n;
    if (o0 >= n) o0 -= n;
    const float v_r1 = m * rb, v_r0 = m - v_r1;
    const float v_rc11 = v_r1 * cb, v_rc10 = v_r1 - v_rc11, v_rc01 = v_r0 * cb, v_rc00 = v_r0 - v_rc01;
    const int idx = ((r0 + 1) * (d + 2) + c0 + 1) * (n + 2) + o0;
    const float v[4] = {v_rc00, v_rc01, v_rc10, v_rc11};
    const int base[4] = {idx, idx + (n + 2), idx + (d + 2) * (n + 2), idx + (d + 3) * (n + 2)};
    for (int q = 0; q < 4; ++q) {
      const float hi = v[q] * ob;
      hist[base[q]] += v[q] - hi;
      hist[base[q] + 1] += hi;
    }
  }
  float raw[d * d * n];
  for (int i = 0; i < d; ++i)
    for (int j = 0; j < d; ++j) {
      const int idx = ((i + 1) * (d + 2) + (j + 1)) * (n + 2);
      hist[idx] += hist[idx + n];
      hist[idx + 1] += hist[idx + n + 1];
      for (int k = 0; k < n; ++k) raw[(i * d + j) * n + k] = hist[idx + k];
    }
  float nrm2 = 0;
  for (float x : raw) nrm2 += x * x;
  const float thr = std::sqrt(nrm2) * 0.2f;
  nrm2 = 0;
  for (float& x : raw) {
    x = std::min(x, thr);
    nrm2 += x * x;
  }
  const float scale = 512.f / std::max(std::sqrt(nrm2), FLT_EPSILON);
  for (int k = 0; k < d * d * n; ++k) out[k] = cv::saturate_cast<uchar>(raw[k] * scale);
}

}  // namespace

PatchCanvas LayOutPatches(const std::vector<cv::Mat>& patches) {
  PatchCanvas c;
  if (patches.empty()) return c;
  const int p = patches[0].cols, pad = 12, cell = p + 2 * pad;
  const int cols = static_cast<int>(std::ceil(std::sqrt(double(patches.size()))));
  const int rows = static_cast<int>((patches.size() + cols - 1) / cols);
  c.image = cv::Mat(rows * cell, cols * cell, CV_8U, cv::Scalar(0));
  for (std::size_t i = 0; i < patches.size(); ++i) {
    const int x0 = static_cast<int>(i % cols) * cell, y0 = static_cast<int>(i / cols) * cell;
    cv::Mat roi = c.image(cv::Rect(x0, y0, cell, cell));
    cv::copyMakeBorder(patches[i], roi, pad, pad, pad, pad, cv::BORDER_REPLICATE);
    c.centres.emplace_back(cvRound(x0 + pad + 0.5f * (p - 1)), cvRound(y0 + pad + 0.5f * (p - 1)));
  }
  return c;
}

cv::Mat SiftPatchDescriptors(const std::vector<cv::Mat>& patches) {
  if (patches.empty()) return cv::Mat(0, 128, CV_32F);
  const int p = patches[0].cols;
  // All patches on one canvas, blurred once to SIFT's base scale (sigma 1.6 over an assumed
  // 0.5 of the camera: OpenCV's createInitialImage). cv::SIFT's compute() on this canvas
  // gives the same descriptors (FastDescriptorsMatchOpenCvSift checks it) but builds five
  // more pyramid levels it never reads: 60 % of FAST+3D's time.
  const PatchCanvas layout = LayOutPatches(patches);
  cv::Mat base;
  layout.image.convertTo(base, CV_32F);
  const float sig_diff = std::sqrt(std::max(1.6f * 1.6f - 0.5f * 0.5f, 0.01f));
  cv::GaussianBlur(base, base, cv::Size(), sig_diff, sig_diff);
  // The 4 x 4 histogram grid spans 6 x size pixels: size = p / 6 covers the patch.
  const float scl = 0.5f * (p / 6.0f);
  cv::Mat desc(static_cast<int>(patches.size()), 128, CV_32F);
  for (int i = 0; i < desc.rows; ++i) SiftDescriptorAt(base, layout.centres[i], scl, desc.ptr<float>(i));
  return desc;
}

PlaceFeatures ExtractFast3d(const SensorImage& image, const Fast3dOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  const cv::Mat gray = Gray(image);
  PlaceFeatures f;
  const std::vector<cv::KeyPoint> kps = DetectFast3d(gray, image.depth, o, &f.fast_points);
  f.salient_points = static_cast<int>(kps.size());
  const auto t1 = std::chrono::steady_clock::now();
  DepthCloudOptions co;
  co.normals = false;
  const OrganizedCloud cloud = DepthToCloud(image.depth, image.intrinsics, Eigen::Isometry3d::Identity(), co);
  std::vector<cv::Mat> patches;
  for (const cv::KeyPoint& kp : kps) {
    PlanarNeighbourhood n;
    if (!FitNeighbourhoodPlane(cloud, image.intrinsics, kp.pt, static_cast<int>(kp.size), o, &n)) continue;
    cv::Mat patch = RectifiedPatch(gray, image.intrinsics, n, o.patch_px);
    if (patch.empty()) continue;
    patches.push_back(std::move(patch));
    f.pixels.push_back(kp.pt);
    f.points_in_cam.push_back(n.centre);
  }
  f.descriptors = SiftPatchDescriptors(patches);
  const auto t2 = std::chrono::steady_clock::now();
  f.time_detect_s = Seconds(t0, t1);
  f.time_describe_s = Seconds(t1, t2);
  return f;
}

PlaceFeatures ExtractSift(const SensorImage& image, int nfeatures) {
  const auto t0 = std::chrono::steady_clock::now();
  const cv::Mat gray = Gray(image);
  std::vector<cv::KeyPoint> kps;
  cv::Mat desc;
  cv::SIFT::create(nfeatures)->detectAndCompute(gray, cv::noArray(), kps, desc);
  PlaceFeatures f;
  f.fast_points = static_cast<int>(kps.size());
  f.descriptors = cv::Mat(0, 128, CV_32F);
  for (std::size_t i = 0; i < kps.size(); ++i) {
    const int u = std::clamp(cvRound(kps[i].pt.x), 0, gray.cols - 1);
    const int v = std::clamp(cvRound(kps[i].pt.y), 0, gray.rows - 1);
    const float d = image.depth.at<float>(v, u);
    if (!(d > 0)) continue;
    f.pixels.push_back(kps[i].pt);
    f.points_in_cam.push_back(image.intrinsics.Unproject(Eigen::Vector2d(kps[i].pt.x, kps[i].pt.y), double(d)));
    f.descriptors.push_back(desc.row(static_cast<int>(i)));
  }
  f.salient_points = static_cast<int>(f.pixels.size());
  f.time_detect_s = Seconds(t0, std::chrono::steady_clock::now());
  return f;
}

}  // namespace testbed::fast3d
