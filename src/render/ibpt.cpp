// Instant bidirectional path tracing: per pixel sample a camera path (implicit and
// explicit strategies) and a light path (the light strategy), combined by MIS
// (kernels/ibpt.cl, kernels/integrators/mis.h).
#include "render/session.h"

namespace selmlt {

void RenderIbpt(RenderSession& s) {
  RunSamplePasses(s, "ibpt.cl", "ibpt_render",
                  {&s.film->direct, &s.film->indirect, &s.film->splat_direct, &s.film->splat_indirect}, "ibpt");
}

}  // namespace selmlt
