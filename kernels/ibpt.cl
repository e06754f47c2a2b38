/* Instant bidirectional path tracing: per pixel sample, one camera sub-path (implicit and
 * explicit strategies, written to the pixel) and one light sub-path (the light strategy,
 * splatted), all three weighted by MIS (integrators/mis.h). The two sub-paths draw from
 * separate streams of the same sample source. */
#include "common/prelude.h"

#if !defined(SL_SOURCE_ARRAY)
#include "integrators/pixel_samples.h"

__kernel void ibpt_render(SL_SCENE_PARAMS, __global float4* film_direct, __global float4* film_indirect,
                          __global float4* splat_direct, __global float4* splat_indirect, uint seed, uint first_sample,
                          uint spp) {
  int pixel = get_global_id(0);
  SL_SCENE_INIT(s);
  if (pixel >= s.cam->width * s.cam->height) return;
  render_pixel_samples(&s, pixel, seed, first_sample, spp, film_direct, film_indirect, splat_direct, splat_indirect, 1);
}
#endif
