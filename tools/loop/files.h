#pragma once
// Files of the orchestration library (tools/loop): whole text files read in one call,
// JSON output written atomically (a reader never sees half a file), and the --shard
// split of generate and sweep.
//
//   WriteJsonAtomic(run / "SCORES.json", scores);
//   const std::string text = ReadTextFile(run / "bench.json");
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

namespace testbed {

// The whole file as bytes. Throws std::runtime_error "<file>: cannot read" (or "<file>: a
// folder, expected a file": on Linux a folder opens and reads as nothing).
inline std::string ReadTextFile(const std::filesystem::path& file) {
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec))
    throw std::runtime_error(file.string() + ": a folder, expected a file");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file.string() + ": cannot read");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Writes `j` to `path` through a temporary file and a rename, so a reader never sees
// half a file.
inline void WriteJsonAtomic(const std::filesystem::path& path, const nlohmann::json& j) {
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp);
    if (!out) throw std::runtime_error(path.string() + ": cannot open for writing");
    out << j.dump(2) << "\n";
    if (!out) throw std::runtime_error(path.string() + ": write failed");
  }
  std::filesystem::rename(tmp, path);
}

// One shard of a run: the items with index % count == index (generate's scenes, a
// sweep's grid points).
struct Shard {
  int index = 0, count = 1;
};

// --shard i/n of generate and sweep ("" = 0/1). Throws
// std::invalid_argument naming the flag on a malformed value or i outside [0, n).
inline Shard ParseShard(const std::string& s) {
  Shard sh;
  if (s.empty()) return sh;
  const auto slash = s.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument("");
    std::size_t a = 0, b = 0;
    sh.index = std::stoi(s.substr(0, slash), &a);
    sh.count = std::stoi(s.substr(slash + 1), &b);
    if (a != slash || b != s.size() - slash - 1) throw std::invalid_argument("");
  } catch (const std::exception&) {
    throw std::invalid_argument("--shard: expected i/n, got '" + s + "'");
  }
  if (sh.count < 1 || sh.index < 0 || sh.index >= sh.count)
    throw std::invalid_argument("--shard: need 0 <= i < n, got '" + s + "'");
  return sh;
}

}  // namespace testbed
