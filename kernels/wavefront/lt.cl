/* Wavefront light tracing (SELMLT_KERNELS=wavefront; src/render/wavefront.cpp): the
 * megakernel's light paths (integrators/light_path.h, no camera strategies) cut into the
 * stages of kernels/wavefront/pt.cl, with the same argument lists:
 *
 *   wf_lt_generate  a wave of (path index, sample) light paths: emission sampled, the
 *                   emitter's own camera connection (-> shadow queue), the first ray
 *                   (-> extend queue)
 *   wf_lt_extend    closest hit of every queued ray
 *   wf_lt_shade     the vertex's camera connection (-> shadow queue), adjoint BSDF sample
 *                   and Russian roulette (-> the next extend queue)
 *   wf_lt_shadow    the shadow rays to the camera; visible connections splatted
 *
 * Splats land anywhere and are added atomically, in the megakernel as here, so the film's
 * sums differ from the megakernel's only in the order of those float additions.
 *
 * Built with SL_WF_IBPT these are IBPT's light sub-paths: every connection weighted by MIS
 * against the camera strategies (SL_WF_MIS, wavefront/path_state.h). Their numbers need no
 * other key: render_pixel_samples draws a pixel sample's light sub-path from the sample
 * source of (pixel, sample), the key lt_render gives (path index, sample), on the light
 * streams its camera sub-path does not touch. So path index = pixel here, and the
 * host runs this wave over the pixel samples of the camera wave just before. */
#include "common/prelude.h"
#include "wavefront/path_state.h"

#if defined(SL_SOURCE_ARRAY) || defined(SL_SOURCE_PSS)
#error "the wavefront kernels key each path's numbers by (path, sample): build them with SL_SOURCE_HASH or SL_SOURCE_SOBOL"
#endif

/* Path i of the wave is sample first_sample + i / chunk of path index first_pixel + i % chunk
 * (lt_render's work item and sample). Returns what to queue (SL_WF_PUSH_*). */
inline int wf_lt_start_path(const SceneData* s, __global float4* st, __global float4* shadows, uint path, uint seed,
                            uint index, uint sample, uint capacity) {
  SampleSource ss;
  sample_source_init(&ss, seed, index, sample);
  LightPath p;
  if (!light_path_start(s, &ss, &p)) return 0;
  int push = SL_WF_PUSH_NEXT;
  ShadowQuery q;
  if (light_path_connect_emitter(s, &p, SL_WF_MIS, path_select_all(), &q) && is_valid_radiance(q.c) && !is_black(q.c)) {
    wf_store_shadow(shadows, path, capacity, &q);
    push |= SL_WF_PUSH_SHADOW;
  }
  wf_store_light_path(st, path, capacity, &p);
  SL_WF_LIGHT(SL_WF_LIGHT_RAY_O).w = as_float(index);
  SL_WF_LIGHT(SL_WF_LIGHT_RAY_D).w = as_float(sample);
  return push;
}

/* counts: [0] extend queue, [1] shadow queue. */
__kernel void wf_lt_generate(SL_SCENE_PARAMS, __global float4* st, __global float4* shadows, __global uint* queue,
                             __global uint* shadow_queue, volatile __global uint* counts, uint seed, uint first_pixel,
                             uint chunk, uint first_sample, uint n, uint capacity) {
  __local uint group[SL_WF_GROUP_SLOTS];
  uint path = get_global_id(0);
  int push = 0;
  if (path < n) {
    SL_SCENE_INIT(s);
    push = wf_lt_start_path(&s, st, shadows, path, seed, first_pixel + path % chunk, first_sample + path / chunk,
                            capacity);
  }
  wf_push_group(queue, shadow_queue, counts, path, push, group);
}

__kernel void wf_lt_extend(SL_SCENE_PARAMS, __global float4* st, __global const uint* queue, uint n, uint capacity) {
  SL_SCENE_INIT(s);
  wf_extend(&s, st, queue, n, capacity);
}

/* One vertex of queued path `path`. Returns what to queue (SL_WF_PUSH_*). */
inline int wf_lt_shade_path(const SceneData* s, __global float4* st, __global float4* shadows, uint path, uint seed,
                            uint capacity) {
  Hit h = wf_load_hit(&SL_WF_LIGHT(SL_WF_LIGHT_HIT));
  if (h.tri < 0) return 0;
  LightPath p;
  wf_load_light_path(st, path, capacity, &p);
  SurfaceHit sh;
  float3 wo, wo_l;
  if (!light_path_arrive(s, &p, &h, &sh, &wo, &wo_l, SL_WF_MIS)) return 0;
  SampleSource ss;
  sample_source_init(&ss, seed, as_uint(SL_WF_LIGHT(SL_WF_LIGHT_RAY_O).w), as_uint(SL_WF_LIGHT(SL_WF_LIGHT_RAY_D).w));
  light_path_disperse(s, &ss, &p, &sh);
  const PathSelect all = path_select_all();
  int push = 0;
  ShadowQuery q;
  if (light_path_connect(s, &p, &sh, wo, wo_l, SL_WF_MIS, all, &q) && is_valid_radiance(q.c) && !is_black(q.c)) {
    wf_store_shadow(shadows, path, capacity, &q);
    push |= SL_WF_PUSH_SHADOW;
  }
  if (light_path_scatter(s, &ss, &p, &h, &sh, wo, wo_l, SL_WF_MIS, all)) {
    wf_store_light_path(st, path, capacity, &p); /* leaves the index and sample lanes */
    push |= SL_WF_PUSH_NEXT;
  }
  return push;
}

SL_WF_SHADE_KERNEL(wf_lt_shade, wf_lt_shade_path)

__kernel void wf_lt_shadow(SL_SCENE_PARAMS, __global float4* st, __global const float4* shadows,
                           __global const uint* shadow_queue, uint n, uint capacity, __global float4* splat_direct,
                           __global float4* splat_indirect) {
  SL_SCENE_INIT(s);
  uint path;
  ShadowQuery q;
  if (wf_queued_shadow_visible(&s, shadows, shadow_queue, n, capacity, &path, &q))
    splat_split(splat_direct, splat_indirect, 0, q.pixel, q.c, q.direct);
}
