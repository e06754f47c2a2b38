// Light tracing: one light path per pixel sample, splatted (kernels/lt.cl). Pixels whose
// camera vertex is a delta surface, or that see the environment, cannot be reached; the
// G-buffer marks them and the render stats count them.
#include "render/session.h"

namespace selmlt {

RenderResult RenderLightTracing(RenderSession& s) {
  RunSamplePasses(s, "lt");
  return s.Result();
}

}  // namespace selmlt
