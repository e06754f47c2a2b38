// Path tracing: one camera path per pixel sample (kernels/pt.cl), or with
// SELMLT_KERNELS=wavefront the same paths by stage kernels (src/render/wavefront.cpp).
#include "render/session.h"
#include "render/wavefront.h"

namespace selmlt {

RenderResult RenderPathTracing(RenderSession& s) {
  const KernelDesign design = KernelDesignFromEnvironment();
  if (design == KernelDesign::kMegakernel)
    RunSamplePasses(s, OmcMethod::kPt);
  else
    RunWavefront(s, OmcMethod::kPt, design);
  return s.Result();
}

}  // namespace selmlt
