/* Instant bidirectional path tracing: per pixel sample, one camera sub-path (implicit and
 * explicit strategies, written to the pixel) and one light sub-path (the light strategy,
 * splatted), all three weighted by MIS (integrators/mis.h). The two sub-paths draw from
 * separate streams of the same sample source. */
#include "common/prelude.h"
#include "integrators/camera_path.h"
#include "integrators/light_path.h"

#if !defined(SL_SOURCE_ARRAY)
__kernel void ibpt_render(SL_SCENE_PARAMS, __global float4* film_direct, __global float4* film_indirect,
                          __global float4* splat_direct, __global float4* splat_indirect, uint seed, uint first_sample,
                          uint spp) {
  int pixel = get_global_id(0);
  SL_SCENE_INIT(s);
  int w = s.cam->width;
  if (pixel >= w * s.cam->height) return;
  int px = pixel % w, py = pixel / w;
  float3 sd = (float3)(0.0f), si = (float3)(0.0f);
  for (uint k = 0; k < spp; ++k) {
    SampleSource ss;
    sample_source_init(&ss, seed, (uint)pixel, first_sample + k);
    SplitRadiance r = camera_path_trace(&s, &ss, px, py, 0, 0, 1);
    sd += r.direct;
    si += r.indirect;
    light_path_trace(&s, &ss, splat_direct, splat_indirect, 1);
  }
  film_direct[pixel] += (float4)(sd, (float)spp);
  film_indirect[pixel] += (float4)(si, 0.0f);
}
#endif
