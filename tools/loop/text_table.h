#pragma once
// An aligned text table for the commands' summaries (`testbed runs list`, `testbed
// optimize status`, `testbed runs params`).
#include <algorithm>
#include <iostream>
#include <ostream>
#include <string>
#include <vector>

namespace testbed {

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

}  // namespace testbed
