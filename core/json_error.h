#pragma once
// The error every strict reader of the testbed throws on bad input (core/json_reader.h),
// light enough for public headers: no JSON library behind it.
#include <stdexcept>
#include <string>

namespace testbed {

// Bad input in a JSON document. what() is the full one-line message; the parts are kept.
class JsonError : public std::runtime_error {
 public:
  // message = "SOURCE: JSON_PATH: constraint" ("SOURCE: constraint" when path empty).
  JsonError(const std::string& source, const std::string& json_path,
            const std::string& constraint);
  // Malformed JSON: "SOURCE:LINE:COL: malformed JSON: constraint".
  JsonError(const std::string& source, int line, int column, const std::string& constraint);

  const std::string& source() const { return source_; }
  const std::string& json_path() const { return json_path_; }
  int line() const { return line_; }      // 0 unless malformed JSON
  int column() const { return column_; }  // 0 unless malformed JSON

 private:
  std::string source_, json_path_;
  int line_ = 0, column_ = 0;
};

}  // namespace testbed
