// The progress line on stderr, the one printer every loop of a render reports through
// (the pass loop, the selective method's loop, MMLT's bootstrap): on a terminal one line
// rewritten in place, in a log one line per report, and at most one report every 0.5 s
// (terminal) or 5 s (log), so that a long render shows what it does without filling a file.
#pragma once

#include <chrono>
#include <string>

namespace selmlt {

class ProgressLine {
 public:
  // `on`: progress was asked for (RenderSettings::progress) and this member speaks for
  // the job (alone, or the leader of several).
  explicit ProgressLine(bool on);
  bool On() const { return on_; }
  // Whether a report now would be printed: on, and the period since the last one is over.
  bool Due() const;
  // Prints `text` as the line (on a terminal over the last one); `final` ends it.
  void Print(const std::string& text, bool final);
  // Whether anything was printed yet.
  bool Printed() const { return printed_; }

 private:
  bool on_, tty_, printed_ = false;
  std::chrono::steady_clock::time_point last_;
};

// The line's common tail: "elapsed E s  remaining R s".
std::string ElapsedRemaining(double elapsed, double remaining);

}  // namespace selmlt
