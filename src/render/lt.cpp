// Light tracing: one light path per pixel sample, splatted (kernels/lt.cl; with
// SELMLT_KERNELS=wavefront the same paths by stage kernels, src/render/wavefront.cpp).
// Pixels whose camera vertex is a delta surface, or that see the environment, cannot be
// reached; the G-buffer marks them and the render stats count them.
#include "render/session.h"
#include "render/wavefront.h"

namespace selmlt {

RenderResult RenderLightTracing(RenderSession& s) {
  const KernelDesign design = KernelDesignFromEnvironment();
  if (design == KernelDesign::kMegakernel)
    RunSamplePasses(s, OmcMethod::kLt);
  else
    RunWavefront(s, OmcMethod::kLt, design);
  return s.Result();
}

}  // namespace selmlt
