#include "detectors/run_detector.h"

#include <algorithm>
#include <chrono>
#include <numeric>

#include "core/parallel.h"

namespace testbed {
namespace {

TimedDetections TimedDetect(const Detector& detector, const Capture& capture) {
  TimedDetections out;
  const auto t0 = std::chrono::steady_clock::now();
  out.detections = detector.Detect(capture);
  out.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace

std::vector<std::size_t> TimeOrder(const std::vector<Capture>& captures) {
  std::vector<std::size_t> order(captures.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return captures[a].Image(0).timestamp_s < captures[b].Image(0).timestamp_s;
  });
  return order;
}

std::vector<TimedDetections> DetectAll(const Detector& detector, const std::vector<Capture>& captures,
                                       int threads) {
  std::vector<TimedDetections> out(captures.size());
  if (detector.Sequential()) {
    for (std::size_t i : TimeOrder(captures)) out[i] = TimedDetect(detector, captures[i]);
    return out;
  }
  ParallelFor(captures.size(), threads, [&](std::size_t i) { out[i] = TimedDetect(detector, captures[i]); });
  return out;
}

}  // namespace testbed
