#pragma once
// A one-line progress bar on stderr for long commands: redrawn in place on a terminal,
// printed every 10 % otherwise (logs, CI). Thread-compatible: call Tick from one thread.
//
//   Progress bar("generate", total);
//   for (...) { ...; bar.Tick(); }
//   bar.Done();
#include <chrono>
#include <cstdio>
#include <string>
#include <unistd.h>

namespace testbed {

class Progress {
 public:
  Progress(std::string label, long total)
      : label_(std::move(label)), total_(total), tty_(isatty(fileno(stderr)) != 0),
        start_(std::chrono::steady_clock::now()) {}
  void Tick(long n = 1) {
    done_ += n;
    Draw(false);
  }
  void Done() {
    Draw(true);
    if (tty_) std::fputc('\n', stderr);
  }
  double ElapsedS() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  void Draw(bool final) {
    if (total_ <= 0 || (final && printed_ == done_)) return;
    printed_ = done_;
    const int pct = static_cast<int>(100 * done_ / total_);
    if (!tty_ && !final && pct / 10 == last_decile_) return;
    last_decile_ = pct / 10;
    const double t = ElapsedS();
    const double eta = done_ > 0 ? t * (total_ - done_) / done_ : 0;
    constexpr int kWidth = 30;
    std::string bar(kWidth * done_ / total_, '#');
    bar.resize(kWidth, '.');
    std::fprintf(stderr, "%s%s [%s] %ld/%ld %3d%% %.1fs eta %.1fs%s", tty_ ? "\r" : "",
                 label_.c_str(), bar.c_str(), done_, total_, pct, t, eta, tty_ ? "" : "\n");
    std::fflush(stderr);
  }
  std::string label_;
  long total_;
  long done_ = 0;
  long printed_ = -1;
  bool tty_;
  int last_decile_ = -1;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace testbed
