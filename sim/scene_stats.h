#pragma once
// Per-frame and per-scene statistics of generated data: how visible the targets are,
// how cluttered the image is (paper 000's measure), how far the targets are.
//
//   ClutterOptions copt;
//   FrameStats fs = ComputeFrameStats(frame, scene, copt);   // frame rendered with colour
//   double clutter = fs.clutter;                             // [0, 1]
//
// Clutter (paper 000, section IV-D: "clutter up to 70% of the edge pixels"): the
// fraction of Canny edge pixels of the colour image that do not lie on a target. A
// pixel lies on a target when it is in the union of the targets' visible masks grown by
// `target_dilate_px` (so a target's own silhouette edge, which Canny puts on either side
// of the boundary, counts as the target's). An image without edges has clutter 0.
// Pure functions: the same images give the same numbers.
//
// The per-scene file SPLIT/{scene:06d}/scene_stats.json that `testbed generate` and the
// closed loop write (and eval's breakdowns read) is written here too (WriteSceneStats).
#include <cstdint>
#include <filesystem>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "scenes/scene.h"
#include "sim/frame.h"

namespace testbed {

struct ClutterOptions {
  double canny_low = 50, canny_high = 150;  // cv::Canny hysteresis thresholds (8-bit grey)
  int canny_aperture = 3;                   // Sobel aperture: 3, 5 or 7
  int target_dilate_px = 2;                 // grow target masks before excluding edges
  bool IsValid(std::string* error) const;
};

struct ClutterResult {
  long edge_pixels = 0;         // Canny edge pixels in the image
  long edge_pixels_clutter = 0;  // of those, not on a target
  double fraction = 0;          // edge_pixels_clutter / edge_pixels (0 without edges)
};

// color: CV_8UC3 BGR; target_mask: CV_8U same size, non-zero on targets (visible part).
ClutterResult ClutterFraction(const cv::Mat& color, const cv::Mat& target_mask,
                              const ClutterOptions& options);

// Union of the visible masks of the target instances (is_target) of a frame, CV_8U 0/255.
cv::Mat TargetMask(const FrameGroundTruth& gt, const cv::Size& size);

struct TargetStats {
  int gt_id = 0;
  int obj_id = 0;
  double visib_fract = 0;
  double distance_m = 0;  // camera centre to the object origin
  bool in_view = false;  // px_count_all > 0
};

struct FrameStats {
  int objects = 0;      // instances in the scene (targets + distractors)
  int targets = 0;
  int distractors = 0;
  std::vector<TargetStats> target_stats;  // scene order
  bool has_clutter = false;  // colour was rendered
  ClutterResult clutter;
  double camera_distance_m = 0;     // camera centre to the world origin
  double camera_elevation_deg = 0;  // of the camera centre above the table, seen from the origin
};

FrameStats ComputeFrameStats(const Frame& frame, const Scene& scene, const ClutterOptions& options);

struct OcclusionTargetingResult;

// What scene_stats.json says of one scene: counts, knobs (support texture, background,
// ambient, duplicates, lights), occlusion targeting (when given) and per-frame statistics.
struct SceneStatsInput {
  int scene_id = 0;
  std::uint64_t scene_seed = 0;
  const Scene* scene = nullptr;
  const std::vector<FrameStats>* frames = nullptr;
  const OcclusionTargetingResult* targeting = nullptr;  // null: no occlusion targeting
  // Non-empty: the extra knob "scene" with this value (a sweep's per-scene breakdowns).
  std::string scene_knob;
};

// The file's JSON text as written (keys sorted, 2-space indent, trailing newline).
std::string SceneStatsJsonText(const SceneStatsInput& input);
// Writes it to `file` through a temporary file and a rename (a reader never sees half a
// file). Throws std::runtime_error on I/O failure.
void WriteSceneStats(const std::filesystem::path& file, const SceneStatsInput& input);

}  // namespace testbed
