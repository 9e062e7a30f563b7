#pragma once
// Shared pieces of the `testbed` commands: flag parsing with one-line errors, the
// --threads flag. (Files and tables: tools/loop/files.h, tools/loop/text_table.h.)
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

#include "tools/loop/files.h"
#include "tools/loop/text_table.h"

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

// A seed: decimal digits, at most 2^64 - 1. (CLI11 alone wraps "-1" and clamps an overflow
// to 2^64 - 1 without a word, so two different typos became the same run.)
inline CLI::Validator SeedValue() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos)
          return "expected an integer 0..18446744073709551615, got '" + s + "'";
        const std::string max = "18446744073709551615";
        const std::string digits = s.substr(std::min(s.find_first_not_of('0'), s.size() - 1));
        if (digits.size() > max.size() || (digits.size() == max.size() && digits > max))
          return "above 18446744073709551615: '" + s + "'";
        return "";
      },
      "SEED");
}

}  // namespace testbed
