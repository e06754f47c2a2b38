/* Path tracing kernels. Built with SL_SOURCE_SOBOL or SL_SOURCE_HASH (renders), or SL_SOURCE_ARRAY (tests). */
#include "common/prelude.h"
#include "integrators/camera_path.h"

#if !defined(SL_SOURCE_ARRAY)
#include "integrators/pixel_samples.h"

/* One work item per pixel, `spp` samples each, added to the film. */
__kernel void pt_render(SL_SCENE_PARAMS, __global float4* film_direct, __global float4* film_indirect, uint seed,
                        uint first_sample, uint spp) {
  int pixel = get_global_id(0);
  SL_SCENE_INIT(s);
  if (pixel >= s.cam->width * s.cam->height) return;
  render_pixel_samples(&s, pixel, seed, first_sample, spp, film_direct, film_indirect, 0, 0, 0);
}
#endif

/* One path for one pixel, recording its vertices; with SL_SOURCE_ARRAY the numbers
 * come from `u` (SL_NUM_STREAMS x stride floats). out[0] = direct, out[1] = indirect. */
__kernel void pt_trace_one(SL_SCENE_PARAMS, __global const float* u, int stride, uint seed, uint sample, int px,
                           int py, __global float4* record, int max_record, __global float4* out) {
  if (get_global_id(0) != 0) return;
  SL_SCENE_INIT(s);
  SampleSource ss;
#if defined(SL_SOURCE_ARRAY)
  ss.u = u;
  ss.stride = stride;
  ss.step = 1;
#else
  sample_source_init(&ss, seed, (uint)(py * s.cam->width + px), sample);
#endif
  SplitRadiance r = camera_path_trace(&s, &ss, pixel_sample_position(&ss, px, py), record, max_record, 0, path_select_all());
  out[0] = (float4)(r.direct, 0.0f);
  out[1] = (float4)(r.indirect, 0.0f);
}
