// Paper 001's time claim (Table I: FAST+3D 3.4x faster than SIFT per image) measured as
// CPU time on one thread, so the ratio does not move with how many cores OpenCV's SIFT
// pool gets on a shared machine. Images: p001_pattern (the dead-leaves poster at 1 m,
// kinect_v1), the camera turned by the benchmark's argument in degrees, rendered once.
//
//   build/bin/bench_fast3d --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// BM_Fast3dVsSift/ANGLE: each iteration runs ExtractSift and ExtractFast3d on the same
// image with cv::setNumThreads(1), interleaved, and reports the process CPU time of each
// (counters sift_cpu_ms, fast3d_cpu_ms), their ratio (ratio_sift_over_fast3d, the paper's
// 3.4x) and the point counts. BM_Fast3dStages/0 splits FAST+3D's CPU time into its stages.
#include <benchmark/benchmark.h>

#include <ctime>
#include <map>
#include <memory>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/cpu_time.h"
#include "detectors/fast3d/features.h"
#include "models/model_library.h"
#include "scenes/generators.h"
#include "scenes/preset.h"
#include "scenes/props.h"
#include "sim/depth_cloud.h"
#include "sim/renderer.h"
#include "sim/sensor.h"

namespace {

using namespace testbed;

// One kinect_v1 capture of p001_pattern with the camera turned by `angle_deg`, cached.
const SensorImage& PatternImage(int angle_deg) {
  static std::map<int, SensorImage> cache;
  auto it = cache.find(angle_deg);
  if (it != cache.end()) return it->second;
  ScenePreset preset = FindPreset("p001_pattern");
  preset.places.views_per_place = 1;
  preset.places.angle_deg = Range{double(angle_deg), double(angle_deg)};
  ModelLibrary lib = ModelLibrary::Default();
  AddPropModels(preset, &lib);
  const Scene scene = GenerateScene(preset, lib, SceneSeed(1001, 0));
  Renderer renderer(lib);
  renderer.SetScene(scene);
  const SensorSimulator sim(renderer, LoadSensorPreset("kinect_v1"));
  RenderOptions ro;
  ro.ground_truth = false;
  return cache.emplace(angle_deg, sim.Capture(scene.cameras.at(0), ro, 1001, 0).frame.image).first->second;
}

void BM_Fast3dVsSift(benchmark::State& state) {
  const SensorImage& image = PatternImage(static_cast<int>(state.range(0)));
  const int threads_before = cv::getNumThreads();
  cv::setNumThreads(1);
  double sift_s = 0, fast_s = 0;
  int sift_points = 0, fast_points = 0;
  for (auto _ : state) {
    const double t0 = ProcessCpuSeconds();
    const fast3d::PlaceFeatures s = fast3d::ExtractSift(image, 0);
    const double t1 = ProcessCpuSeconds();
    const fast3d::PlaceFeatures f = fast3d::ExtractFast3d(image, fast3d::Fast3dOptions{});
    const double t2 = ProcessCpuSeconds();
    sift_s += t1 - t0;
    fast_s += t2 - t1;
    sift_points = s.descriptors.rows;
    fast_points = f.descriptors.rows;
    benchmark::DoNotOptimize(s.descriptors.data);
    benchmark::DoNotOptimize(f.descriptors.data);
  }
  cv::setNumThreads(threads_before);
  const double n = static_cast<double>(state.iterations());
  state.counters["sift_cpu_ms"] = 1e3 * sift_s / n;
  state.counters["fast3d_cpu_ms"] = 1e3 * fast_s / n;
  state.counters["ratio_sift_over_fast3d"] = fast_s > 0 ? sift_s / fast_s : 0;
  state.counters["sift_points"] = sift_points;
  state.counters["fast3d_points"] = fast_points;
}

void BM_Fast3dStages(benchmark::State& state) {
  const SensorImage& image = PatternImage(static_cast<int>(state.range(0)));
  const int threads_before = cv::getNumThreads();
  cv::setNumThreads(1);
  const fast3d::Fast3dOptions o;
  double t[5] = {0, 0, 0, 0, 0};  // detect, cloud, planes, warps, sift
  for (auto _ : state) {
    double c0 = ProcessCpuSeconds();
    cv::Mat gray;
    cv::cvtColor(image.color, gray, cv::COLOR_BGR2GRAY);
    const std::vector<cv::KeyPoint> kps = fast3d::DetectFast3d(gray, image.depth, o, nullptr);
    double c1 = ProcessCpuSeconds();
    t[0] += c1 - c0;
    DepthCloudOptions co;
    co.normals = false;
    const OrganizedCloud cloud = DepthToCloud(image.depth, image.intrinsics, Eigen::Isometry3d::Identity(), co);
    c0 = ProcessCpuSeconds();
    t[1] += c0 - c1;
    std::vector<fast3d::PlanarNeighbourhood> planes;
    for (const cv::KeyPoint& kp : kps) {
      fast3d::PlanarNeighbourhood n;
      if (fast3d::FitNeighbourhoodPlane(cloud, image.intrinsics, kp.pt, static_cast<int>(kp.size), o, &n))
        planes.push_back(n);
    }
    c1 = ProcessCpuSeconds();
    t[2] += c1 - c0;
    std::vector<cv::Mat> patches;
    for (const auto& n : planes) {
      cv::Mat p = fast3d::RectifiedPatch(gray, image.intrinsics, n, o.patch_px);
      if (!p.empty()) patches.push_back(p);
    }
    c0 = ProcessCpuSeconds();
    t[3] += c0 - c1;
    const cv::Mat d = fast3d::SiftPatchDescriptors(patches);
    benchmark::DoNotOptimize(d.data);
    t[4] += ProcessCpuSeconds() - c0;
  }
  cv::setNumThreads(threads_before);
  const double n = static_cast<double>(state.iterations());
  const char* names[5] = {"detect_ms", "cloud_ms", "planes_ms", "warps_ms", "sift_ms"};
  for (int i = 0; i < 5; ++i) state.counters[names[i]] = 1e3 * t[i] / n;
}

}  // namespace

BENCHMARK(BM_Fast3dVsSift)->Arg(-60)->Arg(-45)->Arg(0)->Arg(45)->Arg(60)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Fast3dStages)->Arg(0)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
