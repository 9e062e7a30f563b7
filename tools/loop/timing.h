#pragma once
// Wall-clock timing helpers for commands and benchmarks.
#include <algorithm>
#include <chrono>
#include <vector>

namespace testbed {

inline double NowMs() {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

struct TimingSummary {
  double median_ms = 0, min_ms = 0, max_ms = 0;
  int count = 0;
};

inline TimingSummary Summarize(std::vector<double> ms) {
  TimingSummary s;
  if (ms.empty()) return s;
  std::sort(ms.begin(), ms.end());
  s.count = static_cast<int>(ms.size());
  s.min_ms = ms.front();
  s.max_ms = ms.back();
  const std::size_t n = ms.size();
  s.median_ms = n % 2 ? ms[n / 2] : 0.5 * (ms[n / 2 - 1] + ms[n / 2]);
  return s;
}

}  // namespace testbed
