#pragma once
// Depth background subtraction (paper 000, IV-D): the depth of the empty scene, recorded
// before the objects arrive, and the search regions of a later frame: connected groups of
// pixels that are nearer than the background by more than a threshold. Shared by the
// edgelets and vfh pipelines.
//
//   cv::Mat bg = BackgroundDepth(empty_frames);            // per-pixel median, 0 = unknown
//   ForegroundRegions r = FindForegroundRegions(depth, bg, {});
//   for (const cv::Rect& box : r.boxes) ...                // search regions
//   r.labels: CV_32S component per pixel (0 = background) for clusters
#include <vector>

#include <opencv2/core/mat.hpp>

#include "detectors/capture.h"

namespace testbed::edgelets {

struct RegionOptions {
  double min_diff_m = 0.015;     // nearer than the background by at least this...
  double rel_diff = 0.01;        // ...plus this fraction of the depth (sensor noise grows with z)
  int min_area_px = 150;         // smaller components are noise
  int margin_px = 12;            // boxes grow by this on every side
  int open_px = 2;               // morphological opening radius
};

// Per-pixel median of the valid depths of image 0 of the frames (CV_32F, 0 where no frame
// had a valid depth). Empty when there are no frames or no depth.
cv::Mat BackgroundDepth(const std::vector<Capture>& frames);

struct ForegroundRegions {
  cv::Mat mask;                 // CV_8U 0/255 foreground
  cv::Mat labels;               // CV_32S, 0 = background, k = component k (1-based)
  std::vector<cv::Rect> boxes;  // component k at boxes[k - 1], grown by margin_px, clipped
  std::vector<int> areas;       // pixels of each component
};

ForegroundRegions FindForegroundRegions(const cv::Mat& depth, const cv::Mat& background, const RegionOptions& options);

}  // namespace testbed::edgelets
