#pragma once
// A throw-away PostgreSQL server for tests: Debian's postgresql binaries
// (/usr/lib/postgresql/NN/bin: initdb, pg_ctl), a data directory in a fresh temp folder,
// listening only on a unix socket in that folder (no TCP port to collide with), trust
// authentication for the one role "testbed". PostgreSQL refuses to run as root: as root,
// initdb and the server run as the unprivileged user `nobody` (runuser), which owns the
// folder. Stopped (immediate) and removed when the object goes.
//
//   PgTestServer pg;
//   if (!pg.Installed()) GTEST_SKIP() << pg.Error();
//   ASSERT_TRUE(pg.Start()) << pg.Error();
//   ExperimentDb db = ExperimentDb::Open(pg.Url());
#include <pwd.h>
#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tests/cli_test_util.h"

class PgTestServer {
 public:
  PgTestServer() : bin_(FindBinDir()) {}
  ~PgTestServer() {
    if (started_) cli_test::Shell(AsUser() + bin_ + "/pg_ctl -D " + dir_ + "/data -m immediate -w stop");
    if (!dir_.empty()) std::filesystem::remove_all(dir_);
  }
  PgTestServer(const PgTestServer&) = delete;
  PgTestServer& operator=(const PgTestServer&) = delete;

  // The postgres binaries are installed (else Error() says what to install).
  bool Installed() {
    if (!bin_.empty()) return true;
    error_ = "PostgreSQL server binaries not installed (/usr/lib/postgresql/*/bin/initdb; apt-get install "
             "postgresql, or tools/install_deps.sh): skipped";
    return false;
  }

  // initdb + pg_ctl start; false with Error() set (initdb's / the server log's tail).
  bool Start() {
    if (!Installed()) return false;
    char tmpl[] = "/tmp/tbpg.XXXXXX";
    if (!mkdtemp(tmpl)) return Fail("mkdtemp failed");
    dir_ = tmpl;
    if (geteuid() == 0) {
      const struct passwd* pw = getpwnam("nobody");
      if (!pw || chown(dir_.c_str(), pw->pw_uid, pw->pw_gid) != 0) return Fail("cannot hand " + dir_ + " to nobody");
    }
    const cli_test::Result init = cli_test::Shell(AsUser() + bin_ + "/initdb -D " + dir_ +
                                                  "/data -A trust -U testbed -E UTF8 --no-sync --no-instructions");
    if (init.code != 0) return Fail("initdb failed: " + Tail(init.out));
    // fsync off: a test server needs no durability; max_connections for many workers.
    const cli_test::Result start = cli_test::Shell(
        AsUser() + bin_ + "/pg_ctl -D " + dir_ + "/data -l " + dir_ + "/server.log -w -t 30 -o \"-k " + dir_ +
        " -c listen_addresses='' -c fsync=off -c synchronous_commit=off -c max_connections=50\" start");
    if (start.code != 0) {
      std::ifstream log(dir_ + "/server.log");
      std::stringstream ss;
      ss << log.rdbuf();
      return Fail("pg_ctl start failed: " + Tail(start.out) + " | log: " + Tail(ss.str()));
    }
    started_ = true;
    return true;
  }

  // postgresql:// URL of database `db` (the server's default "postgres") on the socket.
  std::string Url(const std::string& db = "postgres") const {
    return "postgresql://testbed@/" + db + "?host=" + dir_;
  }
  const std::string& Error() const { return error_; }
  const std::string& Dir() const { return dir_; }

 private:
  static std::string FindBinDir() {
    std::vector<std::string> dirs;
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator("/usr/lib/postgresql", ec)) {
      if (std::filesystem::exists(e.path() / "bin" / "initdb")) dirs.push_back((e.path() / "bin").string());
    }
    if (dirs.empty()) return "";
    std::sort(dirs.begin(), dirs.end());
    return dirs.back();
  }
  static std::string Tail(const std::string& s) { return s.size() > 600 ? s.substr(s.size() - 600) : s; }
  // As root: as `nobody`, from the server's folder (initdb fails in a working directory
  // it cannot read, e.g. a checkout under /root).
  std::string AsUser() const { return geteuid() == 0 ? "cd " + dir_ + " && runuser -u nobody -- " : ""; }
  bool Fail(const std::string& why) {
    error_ = why;
    return false;
  }

  std::string bin_, dir_, error_;
  bool started_ = false;
};
