#include "detectors/run_detector.h"

#include <chrono>

#include "core/parallel.h"

namespace testbed {

std::vector<TimedDetections> DetectAll(const Detector& detector, const std::vector<Capture>& captures,
                                       int threads) {
  std::vector<TimedDetections> out(captures.size());
  ParallelFor(captures.size(), threads, [&](std::size_t i) {
    const auto t0 = std::chrono::steady_clock::now();
    out[i].detections = detector.Detect(captures[i]);
    out[i].time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  });
  return out;
}

}  // namespace testbed
