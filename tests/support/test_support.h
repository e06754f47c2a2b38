// Helpers shared by the test executables: where the shared scenes and the project's own
// files are, and a lazily created OpenCL device for tests that run kernels.
#pragma once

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

// The selmlt executable run through the shell with `args` (stdout discarded), with
// `env` ("NAME=value ...", may be empty) and `launcher` (e.g. "mpirun -np 2") before it:
// its exit code and what it wrote on stderr.
struct CliRun {
  int code;
  std::string err;
};
CliRun RunSelmlt(const std::string& args, const std::string& env = "", const std::string& launcher = "");

// A string attribute of an image file's header ("" when the file or attribute is missing).
std::string HeaderAttribute(const std::string& path, const std::string& name);

}  // namespace selmlt::test
