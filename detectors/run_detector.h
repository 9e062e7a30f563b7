#pragma once
// Runs a trained detector over a batch of captures. Each capture is detected by one call
// and timed alone (time_s = wall time of that Detect call), and the results come back in
// capture order, so output does not depend on the thread count.
//
// A Sequential() detector gets the captures one at a time, in time order (ascending
// Image(0).timestamp_s, ties in capture order), on the calling thread; any other on up to
// `threads` threads at once.
//
//   std::vector<TimedDetections> d = DetectAll(detector, captures, threads);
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

// The order a sequential detector sees `captures` in: indices by ascending
// Image(0).timestamp_s, ties in capture order.
std::vector<std::size_t> TimeOrder(const std::vector<Capture>& captures);

}  // namespace testbed
