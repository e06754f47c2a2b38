// Building kernel programs: sources embedded at build time (or read from SELMLT_KERNEL_DIR
// while developing), build options naming the scene's features, and a persistent binary
// cache keyed by platform, device, driver version, options and the source's hash.
#pragma once

#include "cl/device.h"

#include <string>

namespace selmlt {

// The full text of a kernel file with its #include "..." lines expanded (each file once).
// Throws DeviceError when a file is missing.
std::string AssembleKernelSource(const std::string& main_file);

struct ProgramBuildStats {
  bool from_cache = false;
  double seconds = 0;
  std::string cache_file;
};

// Builds (or loads from the cache) the program of `main_file` with `options`. A build
// failure throws DeviceError with the log's first error line and the path where the
// whole log was written.
cl::Program BuildProgram(DeviceContext& dc, const std::string& main_file, const std::string& options,
                         ProgramBuildStats* stats = nullptr);

// The cache folder: SELMLT_CACHE_DIR, else $XDG_CACHE_HOME/selmlt, else ~/.cache/selmlt.
std::string ProgramCacheDir();

}  // namespace selmlt
