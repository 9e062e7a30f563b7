#pragma once
// Running the `testbed` binary (or any shell command) from the CLI tests: exit code and
// stdout + stderr; a per-process temp folder and JSON file reading.
#include <sys/wait.h>

#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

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

}  // namespace cli_test
