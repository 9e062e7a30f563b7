// Benchmarks of the Embree renderer (sim/renderer.h) on a 640 x 480 tabletop of ~300k
// triangles over 10 textured objects (spheres, tori, subdivided boxes built here, so the
// benchmark does not depend on the procedural models).
//
//   build/bin/bench_render --benchmark_format=json
//
// Cases (Arg = threads, except BM_BuildBvh where Arg = instances):
//   BM_RawEmbreeDepth/2  Renderer::RawDepth: rtcIntersect16 packets, hit distance only
//   BM_RenderDepth/2     Render with depth only (color = ground_truth = false)
//   BM_RenderFull/2      depth + ids + normals + textured colour + GT masks
//   BM_RenderFullMip/2 BM_RenderFull with mipmaps = true (trilinear; the default is bilinear)
//   BM_RenderPhotoreal/N photoreal colour, N spp, denoised, 2 threads (+ depth, GT masks)
//   BM_BuildBvh/10, /100 a fresh Renderer + SetScene with N instances of the 10 models
//   BM_SensorKinectV1/2, /1  kinect_v1 Capture (depth + RGB + GT) against the ideal
//                        Capture, interleaved: ratio_vs_ideal (target <= 1.6),
//                        ratio_median, cpu_ratio (process CPU time, all threads)
//     build/bin/bench_render --benchmark_filter=BM_SensorKinectV1 --benchmark_min_time=3
// Render cases also time RawDepth on the same frame right after their loop and report
// counters ms, raw_ms, ratio_vs_raw (= ms / raw_ms) and fps.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <ctime>
#include <algorithm>
#include <memory>
#include <vector>

#include "core/cpu_time.h"
#include "models/model_library.h"
#include "core/random.h"
#include "models/procedural.h"
#include "scenes/scene.h"
#include "sim/renderer.h"
#include "sim/stereo_matching.h"

#include <opencv2/calib3d.hpp>
#include "sim/sensor.h"

namespace {

using testbed::Mesh;

constexpr double kPi = 3.14159265358979323846;

std::shared_ptr<const testbed::Texture> CheckerTexture(std::uint64_t seed) {
  auto tex = std::make_shared<testbed::Texture>();
  tex->width = tex->height = 256;
  tex->rgb.resize(256 * 256 * 3);
  testbed::RandomStream rng(seed);
  std::uint8_t pal[2][3];
  for (auto& p : pal) {
    for (auto& c : p) c = static_cast<std::uint8_t>(rng.UniformInt(30, 255));
  }
  for (int y = 0; y < 256; ++y) {
    for (int x = 0; x < 256; ++x) {
      const int k = ((x / 32) + (y / 32)) & 1;
      for (int c = 0; c < 3; ++c) tex->rgb[(y * 256 + x) * 3 + c] = pal[k][c];
    }
  }
  return tex;
}

void SetMaterial(Mesh* m, std::uint64_t seed) {
  testbed::Material mat;
  mat.name = "bench";
  mat.base_color = {1.0f, 1.0f, 1.0f};
  mat.texture = CheckerTexture(seed);
  m->materials = {mat};
}

// UV sphere of radius r resting on z = 0: 2 * seg * (rings - 1) triangles.
Mesh Sphere(float r, int seg, int rings) {
  Mesh m;
  for (int i = 0; i <= rings; ++i) {
    const double th = kPi * i / rings;
    for (int j = 0; j <= seg; ++j) {
      const double ph = 2 * kPi * j / seg;
      const Eigen::Vector3f n(static_cast<float>(std::sin(th) * std::cos(ph)),
                              static_cast<float>(std::sin(th) * std::sin(ph)),
                              static_cast<float>(std::cos(th)));
      m.positions.push_back(r * n + Eigen::Vector3f(0, 0, r));
      m.normals.push_back(n);
      m.uvs.emplace_back(static_cast<float>(j) / seg, 1.0f - static_cast<float>(i) / rings);
    }
  }
  for (int i = 0; i < rings; ++i) {
    for (int j = 0; j < seg; ++j) {
      const int a = i * (seg + 1) + j, b = a + seg + 1;
      if (i > 0) m.triangles.emplace_back(a, b, a + 1);
      if (i < rings - 1) m.triangles.emplace_back(a + 1, b, b + 1);
    }
  }
  return m;
}

// Torus about z (major radius R, tube r) resting on z = 0: 2 * nu * nv triangles.
Mesh Torus(float R, float r, int nu, int nv) {
  Mesh m;
  for (int i = 0; i <= nu; ++i) {
    const double u = 2 * kPi * i / nu;
    for (int j = 0; j <= nv; ++j) {
      const double v = 2 * kPi * j / nv;
      const Eigen::Vector3f n(static_cast<float>(std::cos(v) * std::cos(u)),
                              static_cast<float>(std::cos(v) * std::sin(u)),
                              static_cast<float>(std::sin(v)));
      const Eigen::Vector3f c(static_cast<float>(R * std::cos(u)),
                              static_cast<float>(R * std::sin(u)), r);
      m.positions.push_back(c + r * n);
      m.normals.push_back(n);
      m.uvs.emplace_back(static_cast<float>(i) / nu * 4, static_cast<float>(j) / nv);
    }
  }
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      const int a = i * (nv + 1) + j, b = a + nv + 1;
      m.triangles.emplace_back(a, b, b + 1);
      m.triangles.emplace_back(a, b + 1, a + 1);
    }
  }
  return m;
}

// Box of extents s resting on z = 0, each face an n x n grid: 12 n^2 triangles.
Mesh Box(const Eigen::Vector3f& s, int n) {
  Mesh m;
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign = -1; sign <= 1; sign += 2) {
      Eigen::Vector3f nrm = Eigen::Vector3f::Zero();
      nrm[axis] = static_cast<float>(sign);
      const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
      const int base = static_cast<int>(m.positions.size());
      for (int i = 0; i <= n; ++i) {
        for (int j = 0; j <= n; ++j) {
          Eigen::Vector3f p;
          p[axis] = sign * s[axis] / 2;
          p[a1] = (static_cast<float>(i) / n - 0.5f) * s[a1];
          p[a2] = (static_cast<float>(j) / n - 0.5f) * s[a2];
          p.z() += s.z() / 2;
          m.positions.push_back(p);
          m.normals.push_back(nrm);
          m.uvs.emplace_back(static_cast<float>(i) / n, static_cast<float>(j) / n);
        }
      }
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          const int a = base + i * (n + 1) + j, b = a + n + 1;
          // a1 x a2 = axis: (a, b, b+1) is CCW seen from +axis.
          if (sign > 0) {
            m.triangles.emplace_back(a, b, b + 1);
            m.triangles.emplace_back(a, b + 1, a + 1);
          } else {
            m.triangles.emplace_back(a, b + 1, b);
            m.triangles.emplace_back(a, a + 1, b + 1);
          }
        }
      }
    }
  }
  return m;
}

struct BenchWorld {
  testbed::ModelLibrary library;
  testbed::Scene scene;
  std::size_t triangles = 0;

  BenchWorld() {
    for (int k = 0; k < 10; ++k) {
      Mesh mesh;
      switch (k % 3) {
        case 0: mesh = Sphere(0.04f + 0.004f * k, 173, 88); break;   // 30.3k triangles
        case 1: mesh = Torus(0.045f, 0.018f, 150, 100); break;       // 30.0k
        default: mesh = Box({0.08f, 0.06f, 0.10f}, 50); break;       // 30.0k
      }
      SetMaterial(&mesh, 100 + k);
      triangles += mesh.NumTriangles();
      testbed::Model model = testbed::BuiltinModel(k + 1, "bench_" + std::to_string(k), "bench", std::move(mesh));
      model.textured = true;
      library.Add(std::move(model));
    }
    scene = MakeScene(10);
  }

  // n instances of the 10 models on a grid over the 1.2 x 0.8 m table.
  testbed::Scene MakeScene(int n) const {
    testbed::Scene s;
    s.name = "bench_tabletop";
    s.support.texture = "checker";
    s.support.size_x = 1.2;
    s.support.size_y = 0.8;
    const int cols = n <= 10 ? 5 : 10;
    const int rows = (n + cols - 1) / cols;
    testbed::RandomStream rng(7);
    for (int i = 0; i < n; ++i) {
      testbed::ObjectInstance inst;
      inst.obj_id = i % 10 + 1;
      const double x = ((i % cols) + 0.5) / cols * 0.8 - 0.4;
      const double y = ((i / cols) + 0.5) / rows * 0.4 - 0.2;
      inst.world_from_obj = Eigen::Translation3d(x, y, 0) *
                            Eigen::AngleAxisd(rng.Uniform(0, 2 * kPi), Eigen::Vector3d::UnitZ());
      s.instances.push_back(inst);
    }
    testbed::CameraSpec cam;
    cam.world_from_cam = testbed::LookAt({0.0, -0.75, 0.55}, {0.0, 0.0, 0.03});
    s.cameras.push_back(cam);
    return s;
  }
};

BenchWorld& World() {
  static BenchWorld world;
  return world;
}

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
      .count();
}

// Mean ms of RawDepth over `iters` runs (after one warm-up).
double RawMs(const testbed::Renderer& r, const testbed::CameraSpec& cam, int threads,
             int iters) {
  benchmark::DoNotOptimize(r.RawDepth(cam, threads));
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < iters; ++i) benchmark::DoNotOptimize(r.RawDepth(cam, threads));
  return MsSince(t0) / iters;
}

testbed::Renderer& Prepared() {
  static testbed::Renderer* r = [] {
    auto* p = new testbed::Renderer(World().library);
    p->SetScene(World().scene);
    return p;
  }();
  return *r;
}

void Report(benchmark::State& state, double ms_total, int iters, double raw_ms) {
  const double ms = ms_total / std::max(1, iters);
  state.counters["ms"] = ms;
  state.counters["raw_ms"] = raw_ms;
  state.counters["ratio_vs_raw"] = raw_ms > 0 ? ms / raw_ms : 0;
  state.counters["fps"] = ms > 0 ? 1000.0 / ms : 0;
  state.counters["triangles"] = static_cast<double>(World().triangles);
}

void BM_RawEmbreeDepth(benchmark::State& state) {
  const testbed::Renderer& r = Prepared();
  const auto& cam = World().scene.cameras[0];
  const int threads = static_cast<int>(state.range(0));
  double total = 0;
  int iters = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(r.RawDepth(cam, threads));
    total += MsSince(t0);
    ++iters;
  }
  Report(state, total, iters, total / std::max(1, iters));
}

void RenderCase(benchmark::State& state, const testbed::RenderOptions& opt) {
  const testbed::Renderer& r = Prepared();
  const auto& cam = World().scene.cameras[0];
  double total = 0;
  int iters = 0;
  benchmark::DoNotOptimize(r.Render(cam, opt));  // warm-up (arena, caches)
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(r.Render(cam, opt));
    total += MsSince(t0);
    ++iters;
  }
  Report(state, total, iters, RawMs(r, cam, opt.threads, std::max(10, iters)));
}

void BM_RenderDepth(benchmark::State& state) {
  testbed::RenderOptions opt;
  opt.color = false;
  opt.ground_truth = false;
  opt.threads = static_cast<int>(state.range(0));
  RenderCase(state, opt);
}

void BM_RenderFull(benchmark::State& state) {
  testbed::RenderOptions opt;
  opt.color = true;
  opt.depth = true;
  opt.ground_truth = true;
  opt.normals = true;
  opt.threads = static_cast<int>(state.range(0));
  RenderCase(state, opt);
}

// BM_RenderFull with RenderOptions::mipmaps on (trilinear mip-mapped textures; the
// default is bilinear): the texture filter's cost in one run.
void BM_RenderFullMip(benchmark::State& state) {
  testbed::RenderOptions opt;
  opt.normals = true;
  opt.mipmaps = true;
  opt.threads = static_cast<int>(state.range(0));
  RenderCase(state, opt);
}

// The photoreal colour mode at 640 x 480 with denoising (Arg = spp), GT included.
void BM_RenderPhotoreal(benchmark::State& state) {
  testbed::RenderOptions opt;
  opt.color_mode = testbed::RenderOptions::ColorMode::kPhotoreal;
  opt.photoreal.spp = static_cast<int>(state.range(0));
  opt.photoreal.denoise = true;
  opt.threads = 2;
  RenderCase(state, opt);
}

void BM_BuildBvh(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const testbed::Scene scene = World().MakeScene(n);
  double build_ms = 0, bytes = 0;
  int iters = 0;
  for (auto _ : state) {
    testbed::Renderer r(World().library);
    r.SetScene(scene);
    const testbed::BuildStats s = r.Stats();
    build_ms += s.build_ms;
    bytes = static_cast<double>(s.bvh_bytes);
    ++iters;
  }
  // Top-level rebuild only (model BVHs cached), the per-frame cost of moving objects.
  testbed::Renderer r(World().library);
  r.SetScene(scene);
  double rebuild = 0;
  for (int i = 0; i < 10; ++i) {
    r.SetScene(scene);
    rebuild += r.Stats().build_ms;
  }
  state.counters["build_ms"] = build_ms / std::max(1, iters);
  state.counters["rebuild_top_ms"] = rebuild / 10;
  state.counters["bvh_MB"] = bytes / (1024.0 * 1024.0);
  state.counters["triangles"] = static_cast<double>(r.Stats().triangles);
}

}  // namespace

BENCHMARK(BM_RawEmbreeDepth)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderDepth)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderFull)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderFullMip)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RenderPhotoreal)->Arg(1)->Arg(2)->Arg(4)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BuildBvh)->Arg(10)->Arg(100)->UseRealTime()->Unit(benchmark::kMillisecond);

// 640x480 kinect_v1 frame (depth + RGB + GT through SensorSimulator::Capture) against the
// ideal frame (the same Capture with the "ideal" preset, same camera) in the same run;
// counter ratio_vs_ideal is the sensor model's overhead (target <= 1.6). Each iteration
// captures one kinect_v1 frame and one ideal frame back to back, so both see the same
// machine load; ms / ideal_ms are medians over the iterations, ratio_vs_ideal is their
// quotient and ratio_median the median of the per-iteration ratios.
double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// CPU time (ms) of this process, all threads.
double ProcessCpuMs() { return 1e3 * testbed::ProcessCpuSeconds(); }

void BM_SensorKinectV1(benchmark::State& state) {
  const testbed::Renderer& r = Prepared();
  testbed::CameraSpec cam = World().scene.cameras[0];
  const testbed::SensorSimulator kinect(r, testbed::LoadSensorPreset("kinect_v1"));
  const testbed::SensorSimulator ideal(r, testbed::LoadSensorPreset("ideal"));
  cam.intrinsics = kinect.EffectiveCamera(cam).intrinsics;  // both at 640x480, f 580
  testbed::RenderOptions opt;
  opt.threads = static_cast<int>(state.range(0));
  benchmark::DoNotOptimize(kinect.Capture(cam, opt, 1, 0));  // warm-up
  benchmark::DoNotOptimize(ideal.Capture(cam, opt, 1, 0));
  std::vector<double> k_ms, i_ms, ratios, k_cpu, i_cpu;
  int iters = 0;
  for (auto _ : state) {
    auto t0 = std::chrono::steady_clock::now();
    double c0 = ProcessCpuMs();
    benchmark::DoNotOptimize(kinect.Capture(cam, opt, 1, iters));
    k_ms.push_back(MsSince(t0));
    k_cpu.push_back(ProcessCpuMs() - c0);
    t0 = std::chrono::steady_clock::now();
    c0 = ProcessCpuMs();
    benchmark::DoNotOptimize(ideal.Capture(cam, opt, 1, iters));
    i_ms.push_back(MsSince(t0));
    i_cpu.push_back(ProcessCpuMs() - c0);
    ratios.push_back(i_ms.back() > 0 ? k_ms.back() / i_ms.back() : 0);
    ++iters;
  }
  const double ms = Median(k_ms), ideal_ms = Median(i_ms);
  state.counters["ms"] = ms;
  state.counters["ideal_ms"] = ideal_ms;
  state.counters["ratio_vs_ideal"] = ideal_ms > 0 ? ms / ideal_ms : 0;
  state.counters["ratio_median"] = Median(ratios);
  // CPU time of the whole process (all threads) per frame: less sensitive to other
  // processes on the machine than wall time (but it counts TBB workers' spinning).
  const double kc = Median(k_cpu), ic = Median(i_cpu);
  state.counters["cpu_ms"] = kc;
  state.counters["ideal_cpu_ms"] = ic;
  state.counters["cpu_ratio"] = ic > 0 ? kc / ic : 0;
}
BENCHMARK(BM_SensorKinectV1)->Arg(2)->Arg(1)->UseRealTime()->Unit(benchmark::kMillisecond);

// ---- Faithful stereo (sim/stereo_matching.h) and OpenCV's StereoSGBM for reference. ----
namespace {

testbed::CameraSpec Zed2kCamera() {
  testbed::CameraSpec cam;
  cam.name = "zed_2k";
  cam.intrinsics.width = 2208;
  cam.intrinsics.height = 1242;
  cam.intrinsics.fx = cam.intrinsics.fy = 1208;  // SENSORS.md section 3 [derived]
  cam.intrinsics.cx = 1103.5;
  cam.intrinsics.cy = 620.5;
  cam.min_depth_m = 0.3;
  cam.max_depth_m = 20;
  cam.world_from_cam = testbed::LookAt({0.0, -0.9, 0.7}, {0.0, 0.0, 0.03});
  return cam;
}

// zed_2k faithful stereo at 2208x1242 (baseline 0.12 m, BlenderProc SGBM settings,
// MODE_HH, 256 disparities): render_ms (left + right views + IR) and match_ms separately.
void BM_StereoZed2kFaithful(benchmark::State& state) {
  const testbed::Renderer& r = Prepared();
  const testbed::CameraSpec cam = Zed2kCamera();
  testbed::StereoMatchParams p;
  double render = 0, match = 0;
  int iters = 0;
  for (auto _ : state) {
    const testbed::StereoMatchResult m = testbed::RenderAndMatchStereo(r, cam, 0.12, p, 1, iters);
    benchmark::DoNotOptimize(m.depth_measured.data);
    render += m.render_ms;
    match += m.match_ms;
    ++iters;
  }
  state.counters["render_ms"] = render / std::max(1, iters);
  state.counters["match_ms"] = match / std::max(1, iters);
}

// OpenCV's StereoSGBM alone (same settings, MODE_HH, 128 disparities) on a pair
// rendered once at state.range(0) x state.range(1).
void BM_OpenCvSgbm(benchmark::State& state) {
  const testbed::Renderer& r = Prepared();
  testbed::CameraSpec cam = World().scene.cameras[0];
  const int w = static_cast<int>(state.range(0)), h = static_cast<int>(state.range(1));
  cam.intrinsics.width = w;
  cam.intrinsics.height = h;
  cam.intrinsics.fx = cam.intrinsics.fy = 525.0 * w / 640.0;
  cam.intrinsics.cx = (w - 1) / 2.0;
  cam.intrinsics.cy = (h - 1) / 2.0;
  testbed::StereoMatchParams p;
  p.num_disparities = 128;
  const testbed::StereoMatchResult pair = testbed::RenderAndMatchStereo(r, cam, 0.05, p, 1, 0);
  cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(
      p.min_disparity, p.num_disparities, p.block_size, p.p1, p.p2, p.disp12_max_diff,
      p.pre_filter_cap, p.uniqueness_ratio, p.speckle_window_size, p.speckle_range,
      cv::StereoSGBM::MODE_HH);
  cv::Mat disp;
  double total = 0;
  int iters = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    sgbm->compute(pair.left, pair.right, disp);
    benchmark::DoNotOptimize(disp.data);
    total += MsSince(t0);
    ++iters;
  }
  state.counters["match_ms"] = total / std::max(1, iters);
  state.counters["Mpx"] = w * h / 1e6;
}

}  // namespace

BENCHMARK(BM_StereoZed2kFaithful)->Iterations(3)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OpenCvSgbm)->Args({640, 480})->Args({1280, 720})->UseRealTime()->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
