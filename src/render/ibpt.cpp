// Instant bidirectional path tracing: per pixel sample a camera path (implicit and
// explicit strategies) and a light path (the light strategy), combined by MIS
// (kernels/ibpt.cl, kernels/integrators/mis.h); with SELMLT_KERNELS=wavefront the same
// sub-paths by stage kernels (src/render/wavefront.cpp).
#include "render/session.h"
#include "render/wavefront.h"

namespace selmlt {

RenderResult RenderIbpt(RenderSession& s) {
  const KernelDesign design = KernelDesignFromEnvironment();
  if (design == KernelDesign::kMegakernel)
    RunSamplePasses(s, OmcMethod::kIbpt);
  else
    RunWavefront(s, OmcMethod::kIbpt, design);
  return s.Result();
}

}  // namespace selmlt
