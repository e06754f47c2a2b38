// Wavefront kernels (issue 7: megakernel against wavefront, and the path state's layout):
// the developer knob SELMLT_KERNELS that picks the design, the launches of stage kernels
// both wavefront drivers use, and the driver of pt, lt and ibpt (MMLT's is
// render/mmlt_wavefront.h).
// The megakernel (one work item runs a whole path) stays the default: on PoCL's CPU device
// the wavefront measured slower (bench/results/wavefront.md).
#pragma once

#include "render/session.h"

#include <cstdlib>
#include <map>
#include <string>

namespace selmlt {

enum class KernelDesign {
  kMegakernel,    // one work item per path, the whole path in one kernel (default)
  kWavefrontAos,  // a kernel per stage, path states as an array of structures
  kWavefrontSoa,  // the same, path states as a structure of arrays
};

// SELMLT_KERNELS: unset or "megakernel", "wavefront" (= wavefront-aos), "wavefront-aos",
// "wavefront-soa". Throws std::invalid_argument (one line) for anything else.
KernelDesign KernelDesignFromEnvironment();

// Launches of a wavefront's stage kernels, counted in the session's stats; under
// SELMLT_DEBUG_WAVEFRONT also timed per stage (`what`), printed at the end as
// "wavefront LABEL: STAGE: seconds, launches, work items".
class StageLaunches {
 public:
  StageLaunches(RenderSession& session, std::string label) : s_(session), label_(std::move(label)) {}
  ~StageLaunches();
  StageLaunches(const StageLaunches&) = delete;
  StageLaunches& operator=(const StageLaunches&) = delete;
  void Launch(cl::Kernel& k, size_t items, const std::string& what);
  // Enqueued without waiting (Launch, timed, under SELMLT_DEBUG_WAVEFRONT).
  void Enqueue(cl::Kernel& k, size_t items, const std::string& what);
  // Writes counters[0..n) to `counts`, runs `k` over `items`, and reads them back: the
  // queue lengths the kernel's pushes leave.
  void LaunchCounting(cl::Kernel& k, size_t items, const std::string& what, const cl::Buffer& counts,
                      cl_uint* counters, int n);
  // Reads counters[0..n) back after the launches enqueued before (a blocking read).
  void ReadCounters(const cl::Buffer& counts, cl_uint* counters, int n, const std::string& what);

 private:
  struct Stage {
    double seconds = 0, items = 0;
    long launches = 0;
  };
  RenderSession& s_;
  std::string label_;
  std::map<std::string, Stage> stages_;
  const bool debug_ = std::getenv("SELMLT_DEBUG_WAVEFRONT") != nullptr;
};

// `method` (pt, lt or ibpt) by the wavefront kernels (kernels/wavefront/: pt.cl, lt.cl, for
// ibpt both) in passes against the budget: the same estimator, sample for sample, as the
// method's megakernel.
void RunWavefront(RenderSession& session, OmcMethod method, KernelDesign design);

}  // namespace selmlt
