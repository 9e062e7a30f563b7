#pragma once
// CPU time of this process (all threads, user + system), for benchmarks that must not
// depend on how loaded a shared machine is.
#include <ctime>

namespace testbed {

inline double ProcessCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace testbed
