/* The per-pixel sample loop of the methods whose camera paths own their pixel (PT, IBPT):
 * `spp` samples of one pixel added to the camera film (direct.w counts them), and with
 * `bidirectional` one light sub-path per sample splatted anywhere (IBPT). */
#ifndef SL_PIXEL_SAMPLES_H
#define SL_PIXEL_SAMPLES_H

#include "integrators/camera_path.h"
#include "integrators/light_path.h"

inline void render_pixel_samples(const SceneData* s, int pixel, uint seed, uint first_sample, uint spp,
                                 __global float4* film_direct, __global float4* film_indirect,
                                 __global float4* splat_direct, __global float4* splat_indirect,
                                 const int bidirectional) {
  int w = s->cam->width;
  int px = pixel % w, py = pixel / w;
  float3 sd = (float3)(0.0f), si = (float3)(0.0f);
  for (uint k = 0; k < spp; ++k) {
    SampleSource ss;
    sample_source_init(&ss, seed, (uint)pixel, first_sample + k);
    SplitRadiance r = camera_path_trace(s, &ss, pixel_sample_position(&ss, px, py), 0, 0, bidirectional, path_select_all());
    sd += r.direct;
    si += r.indirect;
    if (bidirectional) light_path_trace(s, &ss, splat_direct, splat_indirect, 1, path_select_all(), 0);
  }
  film_direct[pixel] += (float4)(sd, (float)spp);
  film_indirect[pixel] += (float4)(si, 0.0f);
}

#endif
