#pragma once
// Running the `testbed` binary (or any shell command) from the CLI tests: exit code and
// stdout + stderr; a per-process temp folder and JSON file reading; a `testbed bench` run
// and the files every bench run leaves.
#include <sys/wait.h>

#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include "tests/test_paths.h"

namespace cli_test {

struct Result {
  int code = 0;
  std::string out;  // stdout + stderr
};

// Runs `cmd` through the shell with stderr folded into stdout.
inline Result Shell(const std::string& cmd) {
  Result r;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return {-1, "popen failed"};
  std::array<char, 4096> buf;
  while (fgets(buf.data(), buf.size(), p)) r.out += buf.data();
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// `testbed ARGS` from the build's bin folder; `prefix` goes before it (e.g. "timeout 5 ").
inline Result RunTestbed(const std::string& args, const std::string& prefix = "") {
  return Shell(prefix + std::string(TESTBED_BIN_DIR) + "/testbed " + args);
}

// A fresh folder TMP/PREFIX_PID for one test binary (emptied when first made).
inline std::filesystem::path MakeTempRoot(const std::string& prefix) {
  std::filesystem::path d = std::filesystem::temp_directory_path() / (prefix + "_" + std::to_string(getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

inline nlohmann::json ReadJson(const std::filesystem::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

// Lines of `out` (a one-line error has at most 1).
inline std::size_t LineCount(const std::string& out) {
  std::size_t n = 0;
  for (char c : out) n += c == '\n';
  return n;
}

// `testbed bench ARGS --out ROOT/runs/NAME [--params ROOT/NAME.json]` (the params file is
// written from `params_json` when it is not empty); `prefix` goes before the command (e.g.
// "TESTBED_CACHE=... "). `scores` is SCORES.json when the run wrote it.
struct BenchRun {
  Result result;
  std::filesystem::path dir;
  nlohmann::json scores;
};
inline BenchRun RunBench(const std::filesystem::path& root, const std::string& name, const std::string& args,
                         const std::string& params_json = "", const std::string& prefix = "") {
  BenchRun b;
  b.dir = root / "runs" / name;
  std::string cmd = "bench " + args + " --out " + b.dir.string();
  if (!params_json.empty()) {
    std::filesystem::create_directories(root);
    const std::filesystem::path params = root / (name + ".json");
    std::ofstream(params) << params_json;
    cmd += " --params " + params.string();
  }
  b.result = RunTestbed(cmd, prefix);
  if (std::filesystem::exists(b.dir / "SCORES.json")) b.scores = ReadJson(b.dir / "SCORES.json");
  return b;
}

// What every finished bench run leaves: SCORES.json, results.csv, bench.json, its row in
// the experiment database beside the run folders (and the line saying so), report/index.html.
inline ::testing::AssertionResult HasBenchFiles(const BenchRun& b) {
  for (const char* f : {"SCORES.json", "results.csv", "bench.json", "report/index.html"}) {
    if (!std::filesystem::exists(b.dir / f)) return ::testing::AssertionFailure() << b.dir.string() << ": no " << f;
  }
  if (!std::filesystem::exists(b.dir.parent_path() / "experiments.sqlite"))
    return ::testing::AssertionFailure() << "no experiment database beside " << b.dir.string();
  if (b.result.out.find("experiment database") == std::string::npos)
    return ::testing::AssertionFailure() << "no 'experiment database' line in:\n" << b.result.out;
  return ::testing::AssertionSuccess();
}

}  // namespace cli_test
