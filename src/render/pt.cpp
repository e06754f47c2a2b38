// Path tracing driver: one work item per pixel, a few samples each per launch.
#include "render/session.h"

namespace selmlt {

void RenderPathTracing(RenderSession& s) {
  cl::Program program = s.Program("pt.cl", "-DSL_SOURCE_HASH");
  cl::Kernel kernel(program, "pt_render");
  int a = s.dscene.SetArgs(kernel);
  kernel.setArg(a++, s.film->direct);
  kernel.setArg(a++, s.film->indirect);
  kernel.setArg(a++, cl_uint(s.settings.seed));
  const int first_arg = a;
  size_t pixels = size_t(s.film->width) * s.film->height;
  // Work-groups of 64: measured on PoCL (2 cores, Cornell box 256x256), letting the
  // runtime choose ran 0.41 M paths/s on one core; 64 ran 1.05 M paths/s on both.
  const size_t local = s.work_group_size;
  const size_t global = (pixels + local - 1) / local * local;
  PassLoop loop(s, "pt");
  loop.Run([&](long first, long count) {
    kernel.setArg(first_arg, cl_uint(first));
    kernel.setArg(first_arg + 1, cl_uint(count));
    try {
      s.dc.queue.enqueueNDRangeKernel(kernel, cl::NullRange, cl::NDRange(global), cl::NDRange(local));
      s.dc.queue.finish();
    } catch (const cl::Error& e) {
      throw ClFailure("running pt_render", e);
    }
  });
}

}  // namespace selmlt
