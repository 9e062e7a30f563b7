#include "detectors/external.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <thread>

namespace testbed {

const std::vector<ParamSpec>& ExternalParamSpecs() {
  static const std::vector<ParamSpec> specs = {
      ParamSpec::String("command", "", "shell command; {dataset} {out_csv} {out_dir} {split} are replaced (quoted)", true),
      ParamSpec::String("results", "{out_csv}", "pose results CSV the program writes"),
      ParamSpec::String("detections_2d", "", "BOP 2D detections JSON the program writes (optional)"),
      ParamSpec::Number("timeout_s", 3600, "wall-time limit; the program's process group is killed after it", 0.001, 1e7),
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

// Replaces the placeholders. With `quote`, each value becomes one shell word whatever
// quoting surrounds the placeholder in the template: inside '...' or "..." the quote is
// closed, the single-quoted value inserted and the quote reopened (so "{dataset}" with a
// dataset named d$(touch x) runs nothing).
std::string Substitute(std::string t, const std::filesystem::path& dataset, const std::string& split,
                       const std::filesystem::path& out_csv, bool quote) {
  const std::filesystem::path out_dir =
      out_csv.has_parent_path() ? out_csv.parent_path() : std::filesystem::path(".");
  const std::pair<std::string, std::string> subs[] = {{"{dataset}", dataset.string()},
                                                      {"{out_csv}", out_csv.string()},
                                                      {"{out_dir}", out_dir.string()},
                                                      {"{split}", split}};
  char in_quote = 0;  // 0, '\'' or '"': the shell's quoting state at position i
  std::string out;
  for (std::size_t i = 0; i < t.size();) {
    bool hit = false;
    for (const auto& [k, v] : subs) {
      if (t.compare(i, k.size(), k) == 0) {
        if (!quote) out += v;
        else if (in_quote) out += std::string(1, in_quote) + ShellQuote(v) + std::string(1, in_quote);
        else out += ShellQuote(v);
        i += k.size();
        hit = true;
        break;
      }
    }
    if (hit) continue;
    const char c = t[i++];
    out += c;
    if (!quote) continue;
    if (c == '\\' && in_quote != '\'' && i < t.size()) {
      out += t[i++];  // an escaped character keeps the state
    } else if (in_quote == 0 && (c == '\'' || c == '"')) {
      in_quote = c;
    } else if (c == in_quote) {
      in_quote = 0;
    }
  }
  return out;
}

std::atomic<int> g_signal{0};
void RecordSignal(int sig) { g_signal = sig; }

// Runs /bin/sh -c `command` in its own process group. SIGINT / SIGTERM to the testbed
// kill that group and are raised again once it is gone; so does the time limit (then
// std::runtime_error). Returns the wait status.
int RunInProcessGroup(const std::string& command, double timeout_s) {
  struct sigaction sa {}, old_int{}, old_term{};
  sa.sa_handler = RecordSignal;
  sigemptyset(&sa.sa_mask);
  g_signal = 0;
  sigaction(SIGINT, &sa, &old_int);
  sigaction(SIGTERM, &sa, &old_term);
  const pid_t pid = fork();
  if (pid == 0) {
    setpgid(0, 0);
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  auto restore = [&] {
    sigaction(SIGINT, &old_int, nullptr);
    sigaction(SIGTERM, &old_term, nullptr);
  };
  if (pid < 0) {
    restore();
    throw std::runtime_error("detector 'external': cannot start /bin/sh");
  }
  setpgid(pid, pid);  // also from the parent: no race with the child's own call
  const auto t0 = std::chrono::steady_clock::now();
  int status = 0;
  bool timed_out = false;
  while (waitpid(pid, &status, WNOHANG) == 0) {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (g_signal != 0 || elapsed > timeout_s) {
      timed_out = g_signal == 0;
      kill(-pid, SIGTERM);
      for (int k = 0; k < 100 && waitpid(pid, &status, WNOHANG) == 0; ++k)
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      kill(-pid, SIGKILL);  // whatever of the group is left
      waitpid(pid, &status, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  kill(-pid, SIGKILL);  // children the shell left behind
  restore();
  if (g_signal != 0) raise(g_signal);
  if (timed_out) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%g", timeout_s);
    throw std::runtime_error(std::string("detector 'external': timeout_s: the command ran longer than ") + buf +
                             " s and was killed: " + command);
  }
  return status;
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
  const int status = RunInProcessGroup(run.command, params.Number("timeout_s"));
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
