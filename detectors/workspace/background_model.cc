#include "detectors/workspace/background_model.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/video/background_segm.hpp>
#include <sstream>
#include <stdexcept>

namespace testbed::sharework {

bool BackgroundModelOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& key, double v, const char* c) {
    std::ostringstream o;
    o << key << ": " << c << " (got " << v << ")";
    if (error) *error = o.str();
    return false;
  };
  if (history < 1) return fail("history", history, "must be >= 1");
  if (!(var_threshold > 0)) return fail("var_threshold", var_threshold, "must be > 0");
  if (mixtures < 1) return fail("mixtures", mixtures, "must be >= 1");
  if (flicker_window < 2) return fail("flicker_window", flicker_window, "must be >= 2");
  if (!(flicker_delay_fraction >= 0 && flicker_delay_fraction < 1))
    return fail("flicker_delay_fraction", flicker_delay_fraction, "must be in [0, 1)");
  if (!(flicker_threshold > 0 && flicker_threshold <= 1))
    return fail("flicker_threshold", flicker_threshold, "must be in (0, 1]");
  return true;
}

cv::Mat RgChromaticity(const cv::Mat& bgr, int min_sum) {
  CV_Assert(bgr.type() == CV_8UC3);
  cv::Mat rg(bgr.size(), CV_8UC2);
  for (int y = 0; y < bgr.rows; ++y) {
    const cv::Vec3b* in = bgr.ptr<cv::Vec3b>(y);
    cv::Vec2b* out = rg.ptr<cv::Vec2b>(y);
    for (int x = 0; x < bgr.cols; ++x) {
      const int b = in[x][0], g = in[x][1], r = in[x][2], sum = b + g + r;
      if (sum < min_sum) {
        out[x] = cv::Vec2b(85, 85);  // 1/3 each: grey
      } else {
        out[x] = cv::Vec2b(static_cast<uchar>((255 * r + sum / 2) / sum), static_cast<uchar>((255 * g + sum / 2) / sum));
      }
    }
  }
  return rg;
}

struct CameraBackground::Impl {
  cv::Ptr<cv::BackgroundSubtractorMOG2> mog;
};

CameraBackground::CameraBackground(const BackgroundModelOptions& o) : options_(o), impl_(std::make_unique<Impl>()) {
  std::string error;
  if (!o.IsValid(&error)) throw std::invalid_argument("sharework background: " + error);
  impl_->mog = cv::createBackgroundSubtractorMOG2(o.history, o.var_threshold, false);
  impl_->mog->setNMixtures(o.mixtures);
}

CameraBackground::~CameraBackground() = default;

// The flicker filter (section 4.2.2): after the delayed start, per window of
// flicker_window frames a pixel whose allocation changes counts as a flicker
// observation; its flicker probability is the fraction of such windows.
BackgroundLearnStats CameraBackground::Learn(const std::vector<cv::Mat>& frames, cv::Rect roi) {
  if (frames.empty()) throw std::invalid_argument("sharework background: no empty frames to learn from");
  Begin(frames[0].size(), roi, static_cast<int>(frames.size()));
  for (const cv::Mat& f : frames) AddFrame(f);
  return Finish();
}

void CameraBackground::Begin(cv::Size full, cv::Rect roi, int frames) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (frames < 1) throw std::invalid_argument("sharework background: no empty frames to learn from");
  full_ = full;
  roi_ = roi.area() > 0 ? (roi & cv::Rect(cv::Point(0, 0), full)) : cv::Rect(cv::Point(0, 0), full);
  size_ = roi_.size();
  expected_ = frames;
  added_ = 0;
  windows_ = 0;
  start_ = static_cast<int>(options_.flicker_delay_fraction * frames);
  changed_windows_ = cv::Mat::zeros(size_, CV_16U);
  window_changed_ = cv::Mat::zeros(size_, CV_8U);
  previous_.release();
}

void CameraBackground::AddFrame(const cv::Mat& frame) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (frame.size() != full_) throw std::invalid_argument("sharework background: frames differ in size");
  cv::Mat mask;
  impl_->mog->apply(RgChromaticity(frame(roi_), options_.min_intensity_sum), mask, -1);
  const int f = added_++;
  if (f < start_) return;
  if (!previous_.empty()) window_changed_ |= (mask != previous_);
  previous_ = mask;
  if ((f - start_ + 1) % options_.flicker_window == 0) {
    cv::add(changed_windows_, cv::Scalar(1), changed_windows_, window_changed_);
    window_changed_.setTo(0);
    previous_.release();
    ++windows_;
  }
}

BackgroundLearnStats CameraBackground::Finish() {
  std::lock_guard<std::mutex> lock(mutex_);
  BackgroundLearnStats st;
  flicker_ = cv::Mat::zeros(size_, CV_8U);
  if (options_.flicker_filter && windows_ > 0) {
    cv::Mat prob;
    changed_windows_.convertTo(prob, CV_32F, 1.0 / windows_);
    flicker_ = prob >= options_.flicker_threshold;
  }
  st.frames = added_;
  st.flicker_pixels = cv::countNonZero(flicker_);
  st.flicker_fraction = double(st.flicker_pixels) / (double(size_.area()) + 1e-12);
  cv::Mat flicker_full = cv::Mat::zeros(full_, CV_8U);
  flicker_.copyTo(flicker_full(roi_));
  flicker_ = flicker_full;
  changed_windows_.release(), window_changed_.release(), previous_.release();
  return st;
}

cv::Mat CameraBackground::Foreground(const cv::Mat& bgr) const {
  if (bgr.size() != full_) throw std::invalid_argument("sharework background: image size differs from the background's");
  const cv::Mat rg = RgChromaticity(bgr(roi_), options_.min_intensity_sum);
  cv::Mat mask = cv::Mat::zeros(full_, CV_8U), roi_mask;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    impl_->mog->apply(rg, roi_mask, 0);  // frozen: learning rate 0
  }
  roi_mask.copyTo(mask(roi_));
  mask.setTo(0, flicker_);
  return mask;
}

}  // namespace testbed::sharework
