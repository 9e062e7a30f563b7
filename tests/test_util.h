#pragma once
// What many tests need once: a private temporary folder per test binary and process, and
// reading a file whole. (Paths of the checkout and the binaries: tests/test_paths.h.)
#include <errno.h>  // program_invocation_short_name (glibc)
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "tests/test_paths.h"

namespace testbed::test {

// TMP/BINARY_PID_NAME, removed first; `create` makes it (empty).
inline std::filesystem::path TempDir(const std::string& name, bool create = true) {
  const std::filesystem::path d =
      std::filesystem::temp_directory_path() /
      (std::string(program_invocation_short_name) + "_" + std::to_string(::getpid()) + "_" + name);
  std::filesystem::remove_all(d);
  if (create) std::filesystem::create_directories(d);
  return d;
}

// The bytes of a file ("" when it cannot be read).
inline std::string ReadFile(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

}  // namespace testbed::test
