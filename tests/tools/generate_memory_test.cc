// `testbed generate` keeps its memory flat over thousands of scenes: the peak RSS of a
// 2000-scene run of the tiny test preset stays within 1.25x + 20 MB of a 200-scene run.
// The peak is read with GNU time (`/usr/bin/time -f %M`, Debian package `time`, listed in
// tools/install_deps.sh); without it the test is skipped.
#include <gtest/gtest.h>

#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include "tests/test_paths.h"

namespace fs = std::filesystem;

namespace {

constexpr const char* kGnuTime = "/usr/bin/time";

struct GenRun {
  int code = -1;
  std::string out;
  long peak_kb = -1;
  double wall_s = 0;
};

// Runs `testbed generate ...` under GNU time; its %M (peak RSS, KB) goes to a file so it
// does not mix with the command's own output.
GenRun GenerateUnderTime(const std::string& args, const fs::path& rss_file) {
  const std::string cmd = std::string(kGnuTime) + " -f %M -o " + rss_file.string() + " " +
                          TESTBED_BIN_DIR + "/testbed generate " + args + " 2>&1";
  GenRun r;
  const auto t0 = std::chrono::steady_clock::now();
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  while (fgets(buf.data(), buf.size(), p)) r.out += buf.data();
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::ifstream in(rss_file);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;  // GNU time may print "Command exited..." first
  if (!last.empty()) r.peak_kb = std::strtol(last.c_str(), nullptr, 10);
  return r;
}

}  // namespace

TEST(GenerateMemory, PeakRssIsFlatOverThousandsOfScenes) {
  if (access(kGnuTime, X_OK) != 0) GTEST_SKIP() << kGnuTime << " missing (apt-get install time)";
  const fs::path d = fs::temp_directory_path() / ("testbed_memory_" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  const std::string common = "--preset tiny_test --seed 3 --threads 1 --out ";
  const GenRun small = GenerateUnderTime("--scenes 200 " + common + (d / "s200").string(), d / "rss200");
  ASSERT_EQ(small.code, 0) << small.out;
  const GenRun big = GenerateUnderTime("--scenes 2000 " + common + (d / "s2000").string(), d / "rss2000");
  ASSERT_EQ(big.code, 0) << big.out;
  ASSERT_GT(small.peak_kb, 0);
  ASSERT_GT(big.peak_kb, 0);
  EXPECT_TRUE(fs::exists(d / "s2000" / "test" / "001999" / "scene_gt.json"));
  const double small_mb = small.peak_kb / 1024.0, big_mb = big.peak_kb / 1024.0;
  RecordProperty("peak_rss_200_mb", std::to_string(small_mb));
  RecordProperty("peak_rss_2000_mb", std::to_string(big_mb));
  std::printf("peak RSS: 200 scenes %.1f MB (%.1f s), 2000 scenes %.1f MB (%.1f s)\n", small_mb,
              small.wall_s, big_mb, big.wall_s);
  EXPECT_LE(big_mb, 1.25 * small_mb + 20.0)
      << "peak RSS grows with the scene count: 200 scenes " << small_mb << " MB, 2000 scenes "
      << big_mb << " MB";
  fs::remove_all(d);
}
