// Path tracing: one camera path per pixel sample (kernels/pt.cl).
#include "render/session.h"

namespace selmlt {

void RenderPathTracing(RenderSession& s) {
  RunSamplePasses(s, "pt.cl", "pt_render", {&s.film->direct, &s.film->indirect}, "pt");
}

}  // namespace selmlt
