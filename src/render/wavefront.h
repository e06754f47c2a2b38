// Wavefront kernels (issue 7: megakernel against wavefront, and the path state's layout):
// the developer knob SELMLT_KERNELS that picks the design, and the wavefront drivers.
// The megakernel (one work item runs a whole path) stays the default: on PoCL's CPU device
// the wavefront measured slower (bench/results/wavefront.md).
#pragma once

#include "render/session.h"

namespace selmlt {

enum class KernelDesign {
  kMegakernel,    // one work item per path, the whole path in one kernel (default)
  kWavefrontAos,  // a kernel per stage, path states as an array of structures
  kWavefrontSoa,  // the same, path states as a structure of arrays
};

// SELMLT_KERNELS: unset or "megakernel", "wavefront" (= wavefront-aos), "wavefront-aos",
// "wavefront-soa". Throws std::invalid_argument (one line) for anything else.
KernelDesign KernelDesignFromEnvironment();

// `method` (pt, lt or ibpt) by the wavefront kernels (kernels/wavefront/: pt.cl, lt.cl, for
// ibpt both) in passes against the budget: the same estimator, sample for sample, as the
// method's megakernel.
void RunWavefront(RenderSession& session, const std::string& method, KernelDesign design);

}  // namespace selmlt
