// Instant bidirectional path tracing: per pixel sample a camera path (implicit and
// explicit strategies) and a light path (the light strategy), combined by MIS
// (kernels/ibpt.cl, kernels/integrators/mis.h).
#include "render/session.h"

namespace selmlt {

RenderResult RenderIbpt(RenderSession& s) {
  RunSamplePasses(s, "ibpt");
  return s.Result();
}

}  // namespace selmlt
