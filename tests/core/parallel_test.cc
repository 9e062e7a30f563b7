// The one parallel loop: every index once, results independent of the thread count,
// the lowest failing index's exception rethrown.
#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <vector>

#include "core/parallel.h"
#include "core/random.h"

namespace testbed {
namespace {

TEST(ParallelFor, EveryIndexOnceForAnyThreadCount) {
  for (int threads : {0, 1, 2, 3, 8}) {
    for (std::size_t n : {0u, 1u, 7u, 1000u}) {
      std::vector<std::atomic<int>> hits(n);
      ParallelFor(n, threads, [&](std::size_t i) { hits[i]++; });
      for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(hits[i].load(), 1) << i;
    }
  }
}

TEST(ParallelFor, ResultsDoNotDependOnThreads) {
  auto run = [](int threads) {
    std::vector<double> out(513);
    ParallelFor(out.size(), threads, [&](std::size_t i) {
      out[i] = UniformFromKey(HashKey({42, i}));
    });
    return out;
  };
  const std::vector<double> one = run(1);
  EXPECT_EQ(run(2), one);
  EXPECT_EQ(run(5), one);
}

TEST(ParallelFor, RethrowsAfterTheLoop) {
  for (int threads : {1, 2, 4}) {
    std::atomic<int> ran{0};
    try {
      ParallelFor(50, threads, [&](std::size_t i) {
        ran++;
        if (i == 3 || i == 40) throw std::runtime_error("task " + std::to_string(i));
      });
      FAIL() << "no exception";
    } catch (const std::runtime_error& e) {
      const std::string what = e.what();
      EXPECT_TRUE(what == "task 3" || what == "task 40") << what;
      if (threads == 1) EXPECT_EQ(what, "task 3");
    }
    EXPECT_GE(ran.load(), 4);
  }
}

TEST(ResolveThreads, ZeroMeansAllCores) {
  EXPECT_GE(ResolveThreads(0), 1);
  EXPECT_EQ(ResolveThreads(3), 3);
}

}  // namespace
}  // namespace testbed

namespace testbed {
namespace {

TEST(ParallelForWorkers, NoWorkerRunsTwoTasksAtOnce) {
  for (int threads : {1, 2, 4}) {
    const std::size_t n = 200;
    const std::size_t workers = ParallelWorkers(n, threads);
    EXPECT_LE(workers, static_cast<std::size_t>(ResolveThreads(threads)));
    std::vector<std::atomic<int>> busy(workers);
    std::atomic<int> overlaps{0}, done{0};
    ParallelForWorkers(n, threads, [&](std::size_t w, std::size_t i) {
      ASSERT_LT(w, workers);
      if (busy[w]++ != 0) overlaps++;
      volatile double x = 0;
      for (int k = 0; k < 2000; ++k) x = x + static_cast<double>(i * k);
      busy[w]--;
      done++;
    });
    EXPECT_EQ(overlaps.load(), 0);
    EXPECT_EQ(done.load(), static_cast<int>(n));
  }
}

}  // namespace
}  // namespace testbed
