// Path tracing: one camera path per pixel sample (kernels/pt.cl).
#include "render/session.h"

namespace selmlt {

RenderResult RenderPathTracing(RenderSession& s) {
  RunSamplePasses(s, "pt");
  return s.Result();
}

}  // namespace selmlt
