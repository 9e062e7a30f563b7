#pragma once
// Shared pieces of the `testbed` commands: flag parsing with one-line errors, the
// --threads flag, atomic JSON output files.
#include <CLI/CLI.hpp>
#include <ostream>
#include <vector>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

namespace testbed {

// Parses argv into `app`. Returns -1 to go on, or the exit code when the command is
// done (0 after --help). Bad flags throw std::invalid_argument with CLI11's message.
inline int ParseFlags(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
    return -1;
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    std::cout << app.help("", CLI::AppFormatMode::All);
    return 0;
  } catch (const CLI::ParseError& e) {
    throw std::invalid_argument(std::string(e.what()) + " (see --help)");
  }
}

inline void AddThreadsFlag(CLI::App& app, int& threads) {
  app.add_option("--threads", threads, "worker threads (0 = all cores)")
      ->check(CLI::Range(0, 4096));
}

// The whole file as bytes. Throws std::runtime_error "<file>: cannot read".
inline std::string ReadTextFile(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file.string() + ": cannot read");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Rows as an aligned text table (first row = header, a rule of dashes under it; trailing
// blanks trimmed), e.g. `testbed runs list` and `testbed optimize status`.
inline void PrintTextTable(const std::vector<std::vector<std::string>>& rows, std::ostream& out = std::cout) {
  std::vector<std::size_t> w;
  for (const auto& row : rows) {
    if (w.size() < row.size()) w.resize(row.size(), 0);
    for (std::size_t i = 0; i < row.size(); ++i) w[i] = std::max(w[i], row[i].size());
  }
  for (std::size_t r = 0; r < rows.size(); ++r) {
    std::string line;
    for (std::size_t i = 0; i < rows[r].size(); ++i) {
      std::string cell = rows[r][i];
      if (i + 1 < rows[r].size()) cell.resize(w[i], ' ');
      line += (i ? "  " : "") + cell;
    }
    while (!line.empty() && line.back() == ' ') line.pop_back();
    out << line << "\n";
    if (r == 0) {
      std::string sep;
      for (std::size_t i = 0; i < w.size(); ++i) sep += (i ? "  " : "") + std::string(w[i], '-');
      out << sep << "\n";
    }
  }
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

// --shard i/n of generate and sweep ("" = 0/1). Throws std::invalid_argument naming
// the flag on a malformed value or i outside [0, n).
struct Shard {
  int index = 0, count = 1;
};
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
