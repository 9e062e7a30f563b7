#pragma once
// Runs a trained detector over a batch of captures on several threads. Each capture is
// detected by one thread and timed alone (time_s = wall time of that Detect call), and
// the results come back in capture order, so output does not depend on the thread count.
#include <vector>

#include "detectors/detector.h"

namespace testbed {

struct TimedDetections {
  Detections detections;
  double time_s = 0;  // wall time of Detect for this capture
};

// threads <= 0: hardware concurrency. Exceptions from Detect are rethrown (first one).
std::vector<TimedDetections> DetectAll(const Detector& detector, const std::vector<Capture>& captures,
                                       int threads = 0);

}  // namespace testbed
