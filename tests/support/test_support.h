// Helpers shared by the test executables: where the shared scenes and the project's own
// files are, and a lazily created OpenCL device for tests that run kernels.
#pragma once

#include <functional>
#include <string>

namespace selmlt::test {

// ../shared beside the checkout (SELMLT_SHARED_DIR, overridable by the environment
// variable of the same name).
std::string SharedDir();
// The source tree (scenes/, kernels/).
std::string SourceDir();
// The selmlt executable built with the tests.
std::string SelmltBinary();
// A fresh empty directory under the system temp dir, removed at process exit.
std::string TempDir();

// The selmlt executable run through the shell with `args`, with `env` ("NAME=value ...",
// may be empty) and `launcher` (e.g. "mpirun -np 2") before it: its exit code (-1 when
// it did not exit but was killed, a crash: never mistaken for an error exit) and what it
// wrote on stderr and stdout.
struct CliRun {
  int code;
  std::string err;
  std::string out;
};
CliRun RunSelmlt(const std::string& args, const std::string& env = "", const std::string& launcher = "");

// A selmlt process in the background, for signals mid-render. Tests wait for an event
// the render itself produces (a file it writes, a line it prints), never for a fixed
// time: machines of the same kind differ 3x in speed.
class BackgroundSelmlt {
 public:
  BackgroundSelmlt(const std::string& args, const std::string& env = "");
  ~BackgroundSelmlt();  // kills and reaps it if it still runs
  BackgroundSelmlt(const BackgroundSelmlt&) = delete;
  BackgroundSelmlt& operator=(const BackgroundSelmlt&) = delete;
  // Until `path` exists; false when the process ended first or `timeout_s` passed.
  bool WaitForFile(const std::string& path, double timeout_s = 600);
  // Until its stderr holds `text`; false as above.
  bool WaitForStderr(const std::string& text, double timeout_s = 600);
  void Signal(int sig);
  // Waits for it to end: as RunSelmlt's.
  CliRun Wait();
  std::string Stderr() const;

 private:
  bool WaitFor(const std::function<bool()>& event, double timeout_s);
  int pid_ = -1;
  int status_ = 0;
  bool ended_ = false;
  std::string dir_;
};

// A string attribute of an image file's header ("" when the file or attribute is missing).
std::string HeaderAttribute(const std::string& path, const std::string& name);

}  // namespace selmlt::test
