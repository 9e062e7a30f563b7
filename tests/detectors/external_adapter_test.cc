// The external adapter runs a user's program safely: placeholders are one shell word
// whatever quotes surround them, a time limit kills the program's whole process group,
// and SIGTERM to the testbed takes the program down with it (issue 19, item 8).
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include "detectors/detector.h"
#include "detectors/external.h"
#include "tests/test_util.h"

namespace {

namespace fs = std::filesystem;
using testbed::ParseDetectorParams;
using testbed::RunExternalDetector;

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

testbed::DetectorParams Params(const std::string& command, double timeout_s = 3600) {
  return ParseDetectorParams("external", "{\"command\": " + JsonString(command) +
                                             ", \"timeout_s\": " + std::to_string(timeout_s) + "}");
}

TEST(ExternalAdapter, PlaceholdersInTheTemplatesQuotesStayOneWord) {
  const fs::path d = testbed::test::TempDir("ext_quote");
  const std::string evil = (d / "d$(touch PWNED)'x\"y").string();
  const fs::path out = d / "r.csv";
  for (const std::string& cmd : {std::string("printf '%s\\n' \"{dataset}\" > {out_csv}"),
                                 std::string("printf '%s\\n' '{dataset}' > \"{out_csv}\""),
                                 std::string("printf '%s\\n' pre\"fix-{dataset}\" > {out_csv}")}) {
    const testbed::ExternalRun run = RunExternalDetector(Params(cmd), evil, "test", out);
    const std::string got = testbed::test::ReadFile(out);
    const std::string want = (cmd.find("fix-") != std::string::npos ? "prefix-" : "") + evil + "\n";
    EXPECT_EQ(got, want) << run.command;
  }
  EXPECT_FALSE(fs::exists("PWNED"));
  EXPECT_FALSE(fs::exists(d / "PWNED"));
}

TEST(ExternalAdapter, TimeoutKillsTheWholeProcessGroup) {
  const fs::path d = testbed::test::TempDir("ext_timeout");
  const auto t0 = std::chrono::steady_clock::now();
  try {
    RunExternalDetector(Params("(sleep 1; touch {out_dir}/late) & sleep 30", 0.3), d, "test", d / "r.csv");
    ADD_FAILURE() << "no timeout";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("timeout_s: the command ran longer than 0.3 s"), std::string::npos)
        << e.what();
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_FALSE(fs::exists(d / "late")) << "a child of the program outlived the timeout";
}

TEST(ExternalAdapter, SigtermReachesTheProgram) {
  const fs::path d = testbed::test::TempDir("ext_signal");
  const pid_t pid = fork();
  if (pid == 0) {
    try {
      RunExternalDetector(Params("(sleep 1; touch {out_dir}/late) & sleep 30"), d, "test", d / "r.csv");
    } catch (...) {
    }
    _exit(0);  // not reached when the signal is raised again
  }
  ASSERT_GT(pid, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  kill(pid, SIGTERM);
  int status = 0;
  const auto t0 = std::chrono::steady_clock::now();
  waitpid(pid, &status, 0);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGTERM) << "status " << status;
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_FALSE(fs::exists(d / "late")) << "the program outlived the testbed";
}

TEST(ExternalAdapter, TimeoutIsAStrictParameter) {
  EXPECT_THROW(ParseDetectorParams("external", R"({"command": "true", "timeout_s": 0})"), std::invalid_argument);
  EXPECT_THROW(ParseDetectorParams("external", R"({"command": "true", "timeout_s": "long"})"), std::invalid_argument);
}

}  // namespace
