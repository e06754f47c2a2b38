#include "render/progress.h"

#include <cstdio>

#include <unistd.h>

namespace selmlt {

ProgressLine::ProgressLine(bool on) : on_(on), tty_(::isatty(2)), last_(std::chrono::steady_clock::now()) {}

bool ProgressLine::Due() const {
  return on_ && std::chrono::duration<double>(std::chrono::steady_clock::now() - last_).count() > (tty_ ? 0.5 : 5.0);
}

void ProgressLine::Print(const std::string& text, bool final) {
  if (!on_) return;
  // The trailing spaces clear what a longer line before left on a terminal.
  std::fprintf(stderr, "%s%s   %s", tty_ ? "\r" : "", text.c_str(), final || !tty_ ? "\n" : "");
  std::fflush(stderr);
  printed_ = true;
  last_ = std::chrono::steady_clock::now();
}

std::string ElapsedRemaining(double elapsed, double remaining) {
  char b[96];
  std::snprintf(b, sizeof b, "elapsed %.1f s  remaining %.1f s", elapsed, remaining);
  return b;
}

}  // namespace selmlt
