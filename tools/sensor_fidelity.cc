// sensor_fidelity: the sensor fidelity table of assets/doc/SENSORS.md section 7 (issue 18),
// measured on hand-made scenes and printed as Markdown: per sensor, simulated vs published
// value, ratio, source. `build/bin/sensor_fidelity [--seed S]` (default seed 1001, a held-out
// seed; the tests use 1001-1009 too, the models were tuned on 1-10); --only SENSOR
// measures one sensor; --png DIR writes colour-mapped depth of the kinect scenes.
//
// Measurements (as issue 18 made them): sigma = residual std of a plane fit (1 / z affine
// in the pixel, residuals x z^2) in a central window of a matte grey (0.6) plane; tilt series
// about the camera x axis at 1.5 m; lateral noise = std over rows of the box edge position on
// the non-shadow side (box top 1.0 m over a wall at 1.3 m); shadow width = median per-row
// projector-shadow run beside the box; fill rate = valid fraction of the plane's window;
// intel_d415 on a plane tilted 10 deg (SGBM's sub-pixel locking: fronto-parallel sigma
// depends on the disparity's fraction, two fronto rows show it); azure_kinect_nfov flying
// pixels per edge row against the sub-ray geometry, and multipath on a concave corner
// (indirect / direct on the line against a numerical one-bounce integral, flagged share,
// range bias). SF_D415_Z=z / SF_D415_TILT=deg measure intel_d415 at one distance / tilt.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <chrono>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "sim/fidelity.h"
#include "sim/sensor.h"

namespace testbed {
namespace {

using fidelity::BoxLibrary;
using fidelity::BoxScene;
using fidelity::PlaneScene;

std::uint64_t g_seed = 1001;
std::string g_only;  // --only SENSOR: measure that sensor only
std::string g_png;   // --png DIR: write colour-mapped depth images of the scenes measured
void Png(const std::string& name, const cv::Mat& depth, double z0, double z1) {
  if (g_png.empty()) return;
  cv::Mat u8, c;
  depth.convertTo(u8, CV_8U, 255.0 / (z1 - z0), -255.0 * z0 / (z1 - z0));
  cv::applyColorMap(u8, c, cv::COLORMAP_JET);
  c.setTo(cv::Scalar(0, 0, 0), depth <= 0);
  cv::imwrite(g_png + "/" + name + ".png", c);
}
bool Want(const char* sensor) { return g_only.empty() || g_only == sensor; }

struct Row {
  std::string sensor, quantity;
  double sim = 0, published = 0;
  std::string unit, source;
  double band = 0.15;  // target |ratio - 1|
};
std::vector<Row> g_rows;

void Add(const std::string& sensor, const std::string& q, double sim, double pub,
         const std::string& unit, const std::string& source, double band = 0.15) {
  g_rows.push_back({sensor, q, sim, pub, unit, source, band});
}

// Residual std (m) of the 1 / z plane fit over `win` (fidelity::FitInversePlane; NAN with
// fewer than 20 valid pixels); *fill = valid fraction of the window.
double PlaneSigma(const cv::Mat& depth, cv::Rect win, double* fill) {
  const fidelity::PlaneFit fit = fidelity::FitInversePlane(depth, win, 20);
  if (fill) *fill = fit.fill;
  return fit.sigma_m < 0 ? NAN : fit.sigma_m;
}

cv::Rect Central(const SensorPreset& p, int w, int h) {
  const int W = p.intrinsics ? p.intrinsics->width : 640, H = p.intrinsics ? p.intrinsics->height : 480;
  return cv::Rect(W / 2 - w / 2, H / 2 - h / 2, w, h);
}

SensorFrame CapturePlane(Renderer& r, const SensorPreset& p, const Scene& s) {
  r.SetScene(s);
  RenderOptions ro;
  ro.color = false;
  return SensorSimulator(r, p).Capture(s.cameras[0], ro, g_seed, 0);
}

void KinectNoise(Renderer& r) {
  const SensorPreset p = LoadSensorPreset("kinect_v1");
  const std::string src = "Nguyen et al. 2012, sigma_z = 1.2 + 1.9 (z - 0.4)^2 mm";
  for (double z : {1.0, 1.5, 2.0, 3.0, 3.5}) {
    double fill = 0;
    const double s = PlaneSigma(CapturePlane(r, p, PlaneScene(z)).frame.image.depth,
                                Central(p, 400, 300), &fill);
    Add("kinect_v1", "sigma_z at " + std::to_string(z).substr(0, 3) + " m", s * 1e3,
        AxialSigmaNguyen(p.structured_light, z, 0) * 1e3, "mm", src);
    if (z == 2.0) Add("kinect_v1", "fill rate, plane at 2 m", fill * 100, 100, "%", "a matte plane in range is fully measured");
  }
  for (double deg : {30.0, 45.0, 60.0, 75.0, 80.0}) {
    const SensorFrame f = CapturePlane(r, p, fidelity::TiltedPlaneScene(1.5, deg));
    Png("kinect_v1_tilt" + std::to_string(static_cast<int>(deg)), f.frame.image.depth, 0.5, 4.0);
    double fill = 0;
    const double s = PlaneSigma(f.frame.image.depth, cv::Rect(160, 225, 320, 30), &fill);
    const double pub = AxialSigmaNguyen(p.structured_light, 1.5, deg * M_PI / 180);
    Add("kinect_v1", "sigma_z at 1.5 m, " + std::to_string(static_cast<int>(deg)) + " deg (fill " +
        std::to_string(static_cast<int>(std::lround(fill * 100))) + " %)", s * 1e3, pub * 1e3, "mm",
        "Nguyen 2012 angle term (flat to 60 deg)");
  }
}

// Box edges and shadow: kinect_v1, box top at 1.0 m over a wall at 1.3 m.
void KinectEdges() {
  ModelLibrary lib = BoxLibrary(0.3f);
  Renderer r(lib);
  const Scene s = BoxScene(1.3, 0.3f);
  r.SetScene(s);
  const SensorPreset p = LoadSensorPreset("kinect_v1");
  RenderOptions ro;
  ro.color = false;
  std::vector<double> off, shadow;
  int lattice_n = 0, lattice_on = 0;
  for (int k = 0; k < 4; ++k) {  // four independent draws
    const SensorFrame f = SensorSimulator(r, p).Capture(s.cameras[0], ro, g_seed + k, 0);
    if (k == 0) Png("kinect_v1_box", f.frame.image.depth, 0.9, 1.4);
    const fidelity::BoxEdge e = fidelity::MeasureBoxEdge(f, 190, 290);
    off.insert(off.end(), e.offset_px.begin(), e.offset_px.end());
    shadow.insert(shadow.end(), e.shadow_px.begin(), e.shadow_px.end());
    const double fb = 580.0 * 0.075;
    for (int y = 0; y < 480; ++y)
      for (int x = 0; x < 640; ++x) {
        const float z = f.frame.image.depth.at<float>(y, x);
        if (!(z > 0)) continue;
        ++lattice_n;
        const double q = 8 * fb / z;
        lattice_on += std::fabs(q - std::round(q)) < 2e-3;
      }
  }
  double m = 0, v = 0;
  for (double o : off) m += o;
  m /= off.size();
  for (double o : off) v += (o - m) * (o - m);
  Add("kinect_v1", "lateral noise: edge jitter (std of the edge column)", std::sqrt(v / (off.size() - 1)), 0.8,
      "px", "Nguyen 2012 sigma_L = 0.8 px (fronto)");
  Add("kinect_v1", "edge offset (mean measured - true edge column)", m, 0, "px", "0 (no published offset)", -1);
  std::nth_element(shadow.begin(), shadow.begin() + shadow.size() / 2, shadow.end());
  Add("kinect_v1", "projector shadow width (box 1.0 m, wall 1.3 m)", shadow[shadow.size() / 2],
      580.0 * 0.075 * (1 / 1.0 - 1 / 1.3), "px", "geometry f b (1/z1 - 1/z2)", 0.05);
  Add("kinect_v1", "depths on the 1/8-px disparity lattice", 100.0 * lattice_on / lattice_n, 100, "%",
      "Konolige & Mihelich (ROS kinect_calibration)", 0.05);
}

void StereoAndTof(Renderer& r) {
  const SensorPreset d = LoadSensorPreset("realsense_d435");
  for (double z : {1.0, 2.0, 3.0}) {
    if (!Want("realsense_d435")) break;
    const double s = PlaneSigma(CapturePlane(r, d, PlaneScene(z)).frame.image.depth, Central(d, 600, 400), nullptr);
    Add("realsense_d435", "sigma_z at " + std::to_string(z).substr(0, 3) + " m", s * 1e3,
        z * z * 0.08 / (650 * 0.05) * 1e3, "mm", "Intel D4xx RMS = z^2 subpixel / (f b), subpixel 0.08");
  }
  const SensorPreset i = LoadSensorPreset("intel_d415");
  // intel_d415: OpenCV SGBM's parabolic sub-pixel fit locks towards integers, so on a
  // fronto-parallel plane (one disparity everywhere) sigma depended on that disparity's
  // fraction (x0.93 at fraction 0.07, x2.6 at 0.57) until the ZNCC sub-pixel stage. Intel's RMS is an
  // average over targets; the plane is tilted 10 deg about the camera x axis so the window
  // sweeps 2-10 px of disparity (all fractions), and the formula is RMS'd over the same
  // pixels (their exact z).
  std::vector<double> d415_z = {0.6, 1.0, 2.0};
  if (const char* e = std::getenv("SF_D415_Z")) d415_z = {std::atof(e)};
  const double d415_tilt = std::getenv("SF_D415_TILT") ? std::atof(std::getenv("SF_D415_TILT")) : 10.0;
  for (double z : d415_z) {
    if (!Want("intel_d415")) break;
    double fill = 0;
    const SensorFrame f = CapturePlane(r, i, fidelity::TiltedPlaneScene(z, d415_tilt));
    const cv::Rect win = Central(i, 600, 400);
    const double s = PlaneSigma(f.frame.image.depth, win, &fill);
    double e2 = 0;
    int ne = 0;
    for (int y = win.y; y < win.y + win.height; ++y)
      for (int x = win.x; x < win.x + win.width; ++x) {
        const double ze = f.depth_exact.at<float>(y, x);
        if (!(ze > 0) || !(f.frame.image.depth.at<float>(y, x) > 0)) continue;
        e2 += std::pow(ze * ze * 0.08 / (920 * 0.0545), 2);
        ++ne;
      }
    const std::string zs = std::to_string(z).substr(0, std::getenv("SF_D415_Z") ? 6 : 3);
    Add("intel_d415", "sigma_z at " + zs + " m (textureless plane tilted " + std::to_string(static_cast<int>(d415_tilt)) +
        " deg, dots)", s * 1e3, std::sqrt(e2 / std::max(1, ne)) * 1e3, "mm",
        "Intel D4xx RMS = z^2 subpixel / (f b), subpixel 0.08");
    Add("intel_d415", "fill rate, plane at " + zs + " m", fill * 100, 100, "%", "a matte plane in range");
  }
  // The locking check: fronto-parallel planes near 0.6 m whose disparity fb / z has the
  // fraction 0.07 and 0.57 (alike when there is no locking).
  for (double frac : {0.07, 0.57}) {
    if (!Want("intel_d415") || std::getenv("SF_D415_Z")) break;
    const double fb = 920 * 0.0545, z = fb / (83 + frac);
    const double s = PlaneSigma(CapturePlane(r, i, PlaneScene(z)).frame.image.depth, Central(i, 600, 400), nullptr);
    char q[96];
    std::snprintf(q, sizeof q, "sigma_z at %.4f m fronto-parallel (disparity 83 + %.2f px)", z, frac);
    Add("intel_d415", q, s * 1e3, z * z * 0.08 / fb * 1e3, "mm",
        "Intel formula; OpenCV SGBM's own sub-pixel fit locked (x0.93 vs x2.6), the ZNCC stage does not", -1);
  }
  const SensorPreset a = LoadSensorPreset("azure_kinect_nfov");
  for (double z : {1.0, 2.0, 3.0}) {
    if (!Want("azure_kinect_nfov")) break;
    double fill = 0;
    const double s = PlaneSigma(CapturePlane(r, a, PlaneScene(z)).frame.image.depth, Central(a, 64, 64), &fill);
    Add("azure_kinect_nfov", "sigma_z at " + std::to_string(z).substr(0, 3) + " m (central 64 px)", s * 1e3, 17,
        "mm", "Microsoft spec: random error <= 17 mm (an upper bound: ratio <= 1 passes)", -2);
    if (z == 2.0) {
      Add("azure_kinect_nfov", "sigma_z at 2 m (central 64 px)", s * 1e3, 3.0, "mm",
          "Toelgyessy et al. 2021 (3 mm, upper value at 2 m)", -2);
      Add("azure_kinect_nfov", "fill rate, plane at 2 m", fill * 100, 100, "%", "a matte plane in range");
    }
  }
  const SensorPreset h = LoadSensorPreset("structured_light_hq");
  for (double z : {0.5, 0.8}) {
    if (!Want("structured_light_hq")) break;
    const SensorFrame f = CapturePlane(r, h, PlaneScene(z));
    const double sh = 100.0 * cv::countNonZero(f.invalid_reason == static_cast<int>(DepthInvalid::kProjectorShadow)) /
                      f.invalid_reason.total();
    Add("structured_light_hq", "plane at " + std::to_string(z).substr(0, 3) + " m: valid (no projector shadow)",
        100 - sh, 100, "%", "a scanner's projector covers its working volume", 0.05);
  }
}

// Azure Kinect multipath at a concave corner (two 2 x 2 m walls of IR reflectance rho, seen
// from 1.7 m along the bisector), tap noise and edge filter off so that multipath on minus
// off is the indirect light alone. Physics check: on the corner line the other wall is a
// half-plane at right angles, form factor 1/2, lit as this one (symmetric view), so
// indirect / direct = rho / 2 there (less the finite walls' share; computed in
// CornerLineRatio): measured as the ambiguity threshold at which the line's pixels flip.
double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
void AzureMultipath() {
  ModelLibrary lib = fidelity::CornerLibrary();
  Renderer r(lib);
  const CameraSpec cam = fidelity::CornerCamera();
  r.SetScene(fidelity::CornerScene());
  SensorPreset p = LoadSensorPreset("azure_kinect_nfov");
  p.effects.tof_noise = false;
  p.tof.edge_filter = false;
  RenderOptions ro;
  ro.color = false;
  p.tof.multipath = false;
  auto t0 = std::chrono::steady_clock::now();
  const SensorFrame off = SensorSimulator(r, p).Capture(cam, ro, g_seed, 0);
  const double t_off = Seconds(t0);
  p.tof.multipath = true;
  p.tof.multipath_ambiguous_ratio = 1e6;
  t0 = std::chrono::steady_clock::now();
  const SensorFrame on = SensorSimulator(r, p).Capture(cam, ro, g_seed, 0);
  const double t_on = Seconds(t0);
  std::fprintf(stderr, "azure corner capture: %.2f s without multipath, %.2f s with\n", t_off, t_on);
  // The corner line is the image column where the exact depth peaks (the farthest point).
  const int W = off.depth_exact.cols, H = off.depth_exact.rows;
  std::vector<double> line_bias, away_bias;
  for (int y = H / 2 - 100; y < H / 2 + 100; ++y) {
    int xc = 0;
    for (int x = 1; x < W; ++x)
      if (off.depth_exact.at<float>(y, x) > off.depth_exact.at<float>(y, xc)) xc = x;
    const float a = on.frame.image.depth.at<float>(y, xc), b = off.frame.image.depth.at<float>(y, xc);
    if (a > 0 && b > 0) line_bias.push_back((a - b) * 1e3);
    const float a2 = on.frame.image.depth.at<float>(y, xc - 150), b2 = off.frame.image.depth.at<float>(y, xc - 150);
    if (a2 > 0 && b2 > 0) away_bias.push_back((a2 - b2) * 1e3);
  }
  // Indirect / direct on the corner line: the model against the numerical integral at the
  // same pixel-centre points.
  const CameraSpec ec = ApplyPresetToCamera(cam, p);
  std::vector<double> ratio_sim, ratio_int;
  for (int y = H / 2 - 100; y < H / 2 + 100; y += 20) {
    int xc = 0;
    for (int x = 1; x < W; ++x)
      if (off.depth_exact.at<float>(y, x) > off.depth_exact.at<float>(y, xc)) xc = x;
    const double z = off.depth_exact.at<float>(y, xc);
    const CameraIntrinsics& in = ec.intrinsics;
    const Eigen::Vector3d xw = ec.world_from_cam * Eigen::Vector3d(z * (xc - in.cx) / in.fx, z * (y - in.cy) / in.fy, z);
    ratio_sim.push_back(on.multipath_ratio.at<float>(y, xc));
    ratio_int.push_back(fidelity::CornerIndirectRatio(xw, ec.world_from_cam.translation(), std::pow(0.8, 2.2)));
  }
  const auto mean = [](const std::vector<double>& v) {
    double m = 0;
    for (double x : v) m += x;
    return v.empty() ? NAN : m / v.size();
  };
  Add("azure_kinect_nfov", "multipath: indirect / direct amplitude on a concave corner's line", mean(ratio_sim),
      mean(ratio_int), "", "physics: the other wall's form factor x irradiance (rho / 2 for an infinite corner), numerical integral");
  p.tof.multipath_ambiguous_ratio = LoadSensorPreset("azure_kinect_nfov").tof.multipath_ambiguous_ratio;
  const SensorFrame flagged = SensorSimulator(r, p).Capture(cam, ro, g_seed, 0);
  Add("azure_kinect_nfov", "multipath: pixels flagged `multipath` (ambiguous ratio " +
      std::to_string(p.tof.multipath_ambiguous_ratio).substr(0, 4) + ")",
      100.0 * cv::countNonZero(flagged.invalid_reason == static_cast<int>(DepthInvalid::kMultipath)) / flagged.invalid_reason.total(),
      0, "%", "[design] threshold; the corner's band", -1);
  Add("azure_kinect_nfov", "multipath: range bias on a concave corner's line (rho 0.61, 1.7 m, ambiguity test off)", mean(line_bias), 0,
      "mm", "positive (longer indirect paths); no published figure at this geometry", -1);
  Add("azure_kinect_nfov", "multipath: range bias 150 px from the corner line", mean(away_bias), 0, "mm",
      "positive; grows with the path difference", -1);
}

// Azure Kinect flying pixels at the box's right edge (box top 1.0 m over the floor at
// 1.3 m, turned 2 deg about the vertical so the edge sweeps every sub-pixel position): a
// pixel mixes the two surfaces when its N x N sub-rays are split by the edge, i.e. for
// (N - 1) / N of the edge positions, plus the slant's span over the pixel's sub-ray rows,
// (N - 1) / N tan 2 deg (physics check); tap noise off. Then the share the
// preset's edge filter removes (no published figure).
void AzureFlyingPixels() {
  ModelLibrary lib = BoxLibrary(0.3f);
  Renderer r(lib);
  Scene s = BoxScene(1.3, 0.3f);
  s.instances[0].world_from_obj.linear() = Eigen::AngleAxisd(2 * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  r.SetScene(s);
  SensorPreset p = LoadSensorPreset("azure_kinect_nfov");
  p.effects.tof_noise = false;
  RenderOptions ro;
  ro.color = false;
  const SensorFrame filt = SensorSimulator(r, p).Capture(s.cameras[0], ro, g_seed, 0);
  p.tof.edge_filter = false;
  const SensorFrame raw = SensorSimulator(r, p).Capture(s.cameras[0], ro, g_seed, 0);
  const int cx = static_cast<int>(p.intrinsics->cx), cy = static_cast<int>(p.intrinsics->cy);
  int mixed = 0, kept = 0, rows = 0;
  for (int y = cy - 40; y <= cy + 40; ++y, ++rows)
    for (int x = cx; x < cx + 120; ++x) {
      const float z = raw.frame.image.depth.at<float>(y, x);
      if (!(z > 1.02f && z < 1.28f)) continue;
      ++mixed;
      kept += filt.frame.image.depth.at<float>(y, x) > 0;
    }
  const int N = p.tof.supersample;
  Add("azure_kinect_nfov", "flying pixels per edge row (box edge 1.0 / 1.3 m, edge filter off)",
      static_cast<double>(mixed) / rows, (N - 1.0) / N * (1 + std::tan(2 * M_PI / 180)), "",
      "physics: N x N sub-rays split by the edge, (N - 1) / N (1 + tan 2 deg: the slant's span)", 0.05);
  Add("azure_kinect_nfov", "flying pixels the edge filter keeps", 100.0 * kept / std::max(1, mixed), 0, "%",
      "libfreenect2-style filter [design]; no published figure", -1);
}

void Print() {
  std::printf("| sensor | quantity | simulated | published | ratio | target | source |\n|---|---|---|---|---|---|---|\n");
  for (const Row& r : g_rows) {
    const double ratio = r.published != 0 ? r.sim / r.published : NAN;
    std::string target = "-";
    if (r.band > 0) {
      const bool ok = std::fabs(ratio - 1) <= r.band;
      target = std::string(ok ? "ok" : "OUT") + " (+-" + std::to_string(static_cast<int>(std::lround(r.band * 100))) + " %)";
    } else if (r.band == -2) {
      target = std::string(ratio <= 1.15 ? "ok" : "OUT") + " (<= 1.15)";
    }
    char sim[32], pub[32], rat[32];
    std::snprintf(sim, sizeof sim, "%.2f %s", r.sim, r.unit.c_str());
    std::snprintf(pub, sizeof pub, "%.2f %s", r.published, r.unit.c_str());
    std::snprintf(rat, sizeof rat, std::isfinite(ratio) ? "%.3f" : "-", ratio);
    std::printf("| %s | %s | %s | %s | %s | %s | %s |\n", r.sensor.c_str(), r.quantity.c_str(), sim, pub, rat,
                target.c_str(), r.source.c_str());
  }
}

}  // namespace
}  // namespace testbed

int main(int argc, char** argv) {
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], "--seed") == 0) testbed::g_seed = std::strtoull(argv[i + 1], nullptr, 10);
    else if (std::strcmp(argv[i], "--only") == 0) testbed::g_only = argv[i + 1];
    else if (std::strcmp(argv[i], "--png") == 0) testbed::g_png = argv[i + 1];
  testbed::ModelLibrary lib;
  testbed::Renderer r(lib);
  if (testbed::Want("kinect_v1")) {
    testbed::KinectNoise(r);
    testbed::KinectEdges();
  }
  testbed::StereoAndTof(r);
  if (testbed::Want("azure_kinect_nfov")) {
    testbed::AzureFlyingPixels();
    testbed::AzureMultipath();
  }
  testbed::Print();
  return 0;
}
