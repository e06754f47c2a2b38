/* Light tracing: one light sub-path per work item and sample, every vertex splatted to
 * the camera (integrators/light_path.h). Work item i stands for "pixel" i only to index
 * its random numbers; its splats land anywhere. */
#include "common/prelude.h"
#include "integrators/light_path.h"

#if !defined(SL_SOURCE_ARRAY)
__kernel void lt_render(SL_SCENE_PARAMS, __global float4* splat_direct, __global float4* splat_indirect, uint seed,
                        uint first_sample, uint spp) {
  int path = get_global_id(0);
  SL_SCENE_INIT(s);
  if (path >= s.cam->width * s.cam->height) return;
  for (uint k = 0; k < spp; ++k) {
    SampleSource ss;
    sample_source_init(&ss, seed, (uint)path, first_sample + k);
    light_path_trace(&s, &ss, splat_direct, splat_indirect, 0, path_select_all(), 0);
  }
}
#endif
