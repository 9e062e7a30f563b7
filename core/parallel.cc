#include "core/parallel.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>

namespace testbed {

int ResolveThreads(int threads) {
  if (threads > 0) return threads;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

std::size_t ParallelWorkers(std::size_t n, int threads) {
  return std::max<std::size_t>(1, std::min<std::size_t>(ResolveThreads(threads), n));
}

void ParallelForWorkers(std::size_t n, int threads,
                        const std::function<void(std::size_t worker, std::size_t i)>& task) {
  if (n == 0) return;
  const std::size_t t = ParallelWorkers(n, threads);
  if (t <= 1) {
    for (std::size_t i = 0; i < n; ++i) task(0, i);
    return;
  }
  std::atomic<bool> failed{false};
  std::mutex error_mutex;
  std::exception_ptr error;
  std::size_t error_index = n;
  auto run_one = [&](std::size_t i) {
    if (failed.load(std::memory_order_relaxed)) return;
    // The arena has t slots; a thread's slot index is its worker number.
    const int slot = tbb::this_task_arena::current_thread_index();
    const std::size_t worker = slot >= 0 ? static_cast<std::size_t>(slot) % t : 0;
    try {
      // Isolated: while this task waits on nested parallel work (OpenCV, the renderer),
      // its thread does not pick up another of this loop's tasks, so per-worker state is
      // never entered twice.
      tbb::this_task_arena::isolate([&] { task(worker, i); });
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (i < error_index) {
        error_index = i;
        error = std::current_exception();
      }
      failed = true;
    }
  };
  tbb::task_arena arena(static_cast<int>(t));
  arena.execute([&] {
    // Grain 1: tasks here are coarse (an image, a view, an object), often uneven.
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t i = r.begin(); i != r.end(); ++i) run_one(i);
                      });
  });
  if (error) std::rethrow_exception(error);
}

void ParallelFor(std::size_t n, int threads, const std::function<void(std::size_t)>& task) {
  ParallelForWorkers(n, threads, [&](std::size_t, std::size_t i) { task(i); });
}

}  // namespace testbed
