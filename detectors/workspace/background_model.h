#pragma once
// Paper 004, section 4.2: background subtraction per camera on rg chromaticity. An
// adaptive mixture of Gaussians (Zivkovic; OpenCV BackgroundSubtractorMOG2) learns the
// empty workspace from the background captures and is then frozen (learning rate 0), so
// items brought in later stay foreground. A flicker filter trained alongside marks pixels
// whose allocation keeps changing within 5-frame observation windows (after a delayed
// start); they are always background.
//
//   CameraBackground bg(options);
//   bg.Learn(empty_bgr_frames, roi);     // CV_8UC3 BGR, one camera; roi: the image rect
//                                        // the workspace ROI projects to (empty: all)
//   // or streamed, one frame at a time (memory flat over ~1000 2K frames):
//   bg.Begin(image_size, roi, frames); bg.AddFrame(bgr) x frames; bg.Finish();
//   cv::Mat fg = bg.Foreground(bgr);     // CV_8U 0 / 255 of the full image, flicker
//                                        // pixels removed, 0 outside the rect
//
// Foreground() is const and thread-safe (one mutex per camera: MOG2's apply is not).
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace testbed::sharework {

struct BackgroundModelOptions {
  int history = 1000;            // MOG2 history (the paper: ~1000 images)
  double var_threshold = 16;     // MOG2 squared Mahalanobis threshold (OpenCV's default)
  int mixtures = 5;              // Gaussians per pixel (OpenCV's default)
  int min_intensity_sum = 30;    // R+G+B below this: chromaticity undefined, taken as grey
  int flicker_window = 5;        // frames per observation window (the paper: 5)
  double flicker_delay_fraction = 0.25;  // leading fraction of the frames not observed
  double flicker_threshold = 0.5;        // flicker probability at which a pixel is masked
  bool flicker_filter = true;
  bool IsValid(std::string* error) const;
};

// rg chromaticity (equation 1) as CV_8UC2: r = R / (R + G + B), g = G / (R + G + B), x 255.
cv::Mat RgChromaticity(const cv::Mat& bgr, int min_intensity_sum);

struct BackgroundLearnStats {
  int frames = 0;
  int flicker_pixels = 0;
  double flicker_fraction = 0;
};

class CameraBackground {
 public:
  explicit CameraBackground(const BackgroundModelOptions& options);
  ~CameraBackground();
  BackgroundLearnStats Learn(const std::vector<cv::Mat>& empty_bgr_frames, cv::Rect roi = {});
  // Learn in steps: `frames` is the number of AddFrame calls to come (the flicker filter's
  // delayed start is a fraction of it); Finish computes the flicker mask. Learn(v, roi) ==
  // Begin(v[0].size(), roi, v.size()), AddFrame(v[i]) for each, Finish().
  void Begin(cv::Size image_size, cv::Rect roi, int frames);
  void AddFrame(const cv::Mat& empty_bgr);
  BackgroundLearnStats Finish();
  int FramesAdded() const { return added_; }
  int FramesExpected() const { return expected_; }
  cv::Mat Foreground(const cv::Mat& bgr) const;
  const cv::Mat& FlickerMask() const { return flicker_; }  // CV_8U 255 = flicker, full image
  cv::Size ImageSize() const { return full_; }
  cv::Rect Roi() const { return roi_; }

 private:
  struct Impl;
  BackgroundModelOptions options_;
  std::unique_ptr<Impl> impl_;
  cv::Mat flicker_;
  cv::Size size_;
  cv::Rect roi_;
  cv::Size full_;
  int added_ = 0, expected_ = 0, start_ = 0, windows_ = 0;
  cv::Mat changed_windows_, window_changed_, previous_;
  mutable std::mutex mutex_;
};

}  // namespace testbed::sharework
