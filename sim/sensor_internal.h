#pragma once
// Shared by the sensor model translation units (not a public header).
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>

#include "core/random.h"
#include "sim/sensor_random.h"
#include "sim/sensor.h"

namespace testbed {
struct RayTable;
namespace sensor_internal {

// Per-pixel ray directions (z = 1): the lens ray table when there is one, else pinhole.
struct RayDirs {
  const RayTable* table = nullptr;
  Eigen::Vector3f Dir(const CameraSpec& cam, int u, int v) const;
};

struct CaptureContext {
  const Renderer* renderer = nullptr;
  const SensorPreset* preset = nullptr;
  CameraSpec cam;  // effective camera
  RenderOptions options;
  std::uint64_t seed = 0;
  int frame_index = 0;
  std::uint64_t sensor_id = 0;
  RayDirs dirs;

  // Key of one draw: (seed, frame, sensor, stream, pixel, sub); the first four parts are
  // hashed once per stream (Prefix), so a draw costs one short HashKey.
  std::uint64_t Prefix(SensorStream s) const {
    return HashKey({seed, static_cast<std::uint64_t>(frame_index), sensor_id,
                    static_cast<std::uint64_t>(s)});
  }
  static std::uint64_t Key(std::uint64_t prefix, std::uint64_t pixel, std::uint64_t sub = 0) {
    return HashKey({prefix, pixel, sub});
  }
};

// KeyStream (the per-pixel key of a stream) and ZigguratNormal: sim/sensor_random.h.

Frame RenderWith(const Renderer& renderer, const CameraSpec& cam, const RenderOptions& o,
                 const RayDirs& dirs);
// depth_exact = f.image.depth; reason: kValid / kNoSurface (no hit) / kOutOfRange (hit
// outside the range), from the normals layer (zero on a miss).
void ExactReasons(const Frame& f, cv::Mat& depth_exact, cv::Mat& reason);
// CV_32FC3 camera-frame points of depth (z) along each pixel's ray; 0 where no depth.
// Rows in parallel over `threads` (0 = all); the result does not depend on it.
cv::Mat PointsFromDepth(const CameraSpec& cam, const cv::Mat& depth, const RayDirs& dirs,
                        int threads = 1);
// Same into `pts` (reallocated only when its size or type differs, so a scratch image
// is reused across frames).
void PointsFromDepth(const CameraSpec& cam, const cv::Mat& depth, const RayDirs& dirs,
                     int threads, cv::Mat& pts);
// Linear-light luminance of an sRGB-ish BGR pixel (gamma 2.2).
float LinearLuminance(const std::uint8_t* bgr);

// Runs body(y) for every row in parallel inside an arena of `threads` (0 = all).
// The arena of `threads` workers, created once per count and shared (task_arena::execute
// is thread safe), so a capture does not pay an arena start-up per pass.
inline tbb::task_arena& ArenaFor(int threads) {
  const int n = threads > 0 ? threads : tbb::task_arena::automatic;
  static std::mutex mu;
  static std::map<int, std::unique_ptr<tbb::task_arena>> arenas;
  std::lock_guard<std::mutex> lock(mu);
  auto& a = arenas[n];
  if (!a) a = std::make_unique<tbb::task_arena>(n);
  return *a;
}

template <typename Body>
void ForRows(int threads, int rows, const Body& body) {
  ArenaFor(threads).execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, rows), [&](const tbb::blocked_range<int>& r) {
      for (int y = r.begin(); y != r.end(); ++y) body(y);
    });
  });
}

void ApplyStructuredLight(const CaptureContext& ctx, SensorFrame& out);
// Test hook: the structured-light window filter counts inliers by scanning every window
// pixel (the original form) instead of the window's dot lists; the output is the same
// (SensorStructuredLight.DotListWindowFilterMatchesFullScan). Not for production use.
void SetReferenceWindowFilter(bool on);
void ApplyTimeOfFlight(const CaptureContext& ctx, SensorFrame& out);
void ApplyStereo(const CaptureContext& ctx, SensorFrame& out);

}  // namespace sensor_internal
}  // namespace testbed
