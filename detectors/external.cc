#include "detectors/external.h"

#include <chrono>
#include <cstdlib>
#include <stdexcept>
#include <sys/wait.h>

namespace testbed {

const std::vector<ParamSpec>& ExternalParamSpecs() {
  static const std::vector<ParamSpec> specs = {
      ParamSpec::String("command", "", "shell command; {dataset} {out_csv} {out_dir} {split} are replaced (quoted)", true),
      ParamSpec::String("results", "{out_csv}", "pose results CSV the program writes"),
      ParamSpec::String("detections_2d", "", "BOP 2D detections JSON the program writes (optional)"),
  };
  return specs;
}

std::string ShellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += "'\"'\"'";
    else out += c;
  }
  return out + "'";
}

namespace {
std::string Substitute(std::string t, const std::filesystem::path& dataset, const std::string& split,
                       const std::filesystem::path& out_csv, bool quote) {
  const std::filesystem::path out_dir =
      out_csv.has_parent_path() ? out_csv.parent_path() : std::filesystem::path(".");
  const std::pair<std::string, std::string> subs[] = {{"{dataset}", dataset.string()},
                                                      {"{out_csv}", out_csv.string()},
                                                      {"{out_dir}", out_dir.string()},
                                                      {"{split}", split}};
  std::string out;
  for (std::size_t i = 0; i < t.size();) {
    bool hit = false;
    for (const auto& [k, v] : subs) {
      if (t.compare(i, k.size(), k) == 0) {
        out += quote ? ShellQuote(v) : v;
        i += k.size();
        hit = true;
        break;
      }
    }
    if (!hit) out += t[i++];
  }
  return out;
}
}  // namespace

std::string ExternalCommandLine(const DetectorParams& params, const std::filesystem::path& dataset,
                                const std::string& split, const std::filesystem::path& out_csv) {
  return Substitute(params.String("command"), dataset, split, out_csv, true);
}

ExternalRun RunExternalDetector(const DetectorParams& params, const std::filesystem::path& dataset,
                                const std::string& split, const std::filesystem::path& out_csv) {
  ExternalRun run;
  run.command = ExternalCommandLine(params, dataset, split, out_csv);
  run.results_csv = Substitute(params.String("results"), dataset, split, out_csv, false);
  if (run.results_csv.has_parent_path()) std::filesystem::create_directories(run.results_csv.parent_path());
  std::error_code ec;
  std::filesystem::remove(run.results_csv, ec);  // never read a stale file
  const auto t0 = std::chrono::steady_clock::now();
  const int status = std::system(run.command.c_str());
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  run.exit_code = status == -1 ? -1 : (WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status));
  if (run.exit_code != 0) {
    throw std::runtime_error("detector 'external': command exited with code " +
                             std::to_string(run.exit_code) + ": " + run.command);
  }
  if (!std::filesystem::exists(run.results_csv)) {
    throw std::runtime_error("detector 'external': command did not write " +
                             run.results_csv.string() + ": " + run.command);
  }
  const std::string d2 = params.String("detections_2d");
  if (!d2.empty()) {
    std::filesystem::path p = Substitute(d2, dataset, split, out_csv, false);
    if (std::filesystem::exists(p)) run.detections_2d = p;
  }
  return run;
}

}  // namespace testbed
