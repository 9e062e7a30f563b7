#pragma once
// The one parallel loop of the testbed (TBB underneath, kept out of this header).
//
//   ParallelFor(n, threads, [&](std::size_t i) { out[i] = Work(in[i]); });
//
// Runs task(i) for every i in [0, n) on up to `threads` threads (<= 0: all cores; 1: in
// the calling thread, in order). Determinism is the caller's half of the contract: each
// task writes only its own slot and draws its random numbers from keys of i (core/random.h),
// so results do not depend on the thread count or on which thread ran which index.
// The first exception a task throws (lowest index among those that threw) is rethrown
// after every started task has finished; tasks not yet started are skipped.
#include <cstddef>
#include <functional>

namespace testbed {

// Number of threads that `threads` means here (<= 0: the machine's cores), at least 1.
int ResolveThreads(int threads);

void ParallelFor(std::size_t n, int threads, const std::function<void(std::size_t)>& task);

// As ParallelFor, telling each task which worker runs it: `worker` is in
// [0, ParallelWorkers(n, threads)) and no two tasks with the same worker run at once, so
// a task may use per-worker state (a renderer, scratch buffers) made on first use:
//   std::vector<std::unique_ptr<Renderer>> per(ParallelWorkers(n, threads));
//   ParallelForWorkers(n, threads, [&](std::size_t w, std::size_t i) {
//     if (!per[w]) per[w] = std::make_unique<Renderer>(lib);  ...  });
// The state must not change results (determinism): each task still depends on i only.
std::size_t ParallelWorkers(std::size_t n, int threads);
void ParallelForWorkers(std::size_t n, int threads,
                        const std::function<void(std::size_t worker, std::size_t i)>& task);

}  // namespace testbed
