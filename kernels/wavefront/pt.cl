/* Wavefront path tracing (SELMLT_KERNELS=wavefront; src/render/wavefront.cpp): the
 * megakernel's path tracer (integrators/camera_path.h) cut into one kernel per stage, in
 * the manner of Laine, Karras and Aila, "Megakernels considered harmful" (HPG 2013):
 *
 *   wf_pt_generate  a wave of (pixel, sample) paths, their camera rays -> extend queue
 *   wf_pt_extend    closest hit of every queued ray
 *   wf_pt_shade     emission, next-event estimate (-> shadow queue), BSDF sample and
 *                   Russian roulette (-> the next extend queue)
 *   wf_pt_shadow    the shadow rays; visible estimates added to their path's radiance
 *   wf_pt_finish    each pixel's paths of the wave added to the film
 *
 * The host runs extend, shade and shadow until the extend queue is empty (the argument
 * lists are those of kernels/wavefront/lt.cl, so one host driver runs both). Each stage is a
 * short kernel whose work items all do the same thing, which is what a GPU wants (no work
 * item idles in a long path's divergent tail); the price is the state's round trip
 * through memory (wavefront/path_state.h) and a launch per stage and bounce.
 *
 * The steps are the megakernel's own functions, in the same order, with the same
 * sample-source dimensions (the hash source keyed by pixel and sample): at one seed each
 * path is the megakernel's path, and the film gets the same sums. The wave's paths of one
 * pixel are summed in sample order, as render_pixel_samples sums them.
 *
 * Built with SL_WF_IBPT these are IBPT's camera sub-paths (render_pixel_samples with
 * `bidirectional`): the same stages with the light strategy counted in every weight
 * (SL_WF_MIS, wavefront/path_state.h); kernels/wavefront/lt.cl's light wave over the same
 * pixel samples adds the light sub-paths. */
#include "common/prelude.h"
#include "wavefront/path_state.h"

#if defined(SL_SOURCE_ARRAY) || defined(SL_SOURCE_PSS)
#error "the wavefront kernels key each path's numbers by (pixel, sample): build them with SL_SOURCE_HASH or SL_SOURCE_SOBOL"
#endif

/* Path i of the wave is sample first_sample + i / chunk of pixel first_pixel + i % chunk. */
__kernel void wf_pt_generate(SL_SCENE_PARAMS, __global float4* st, __global float4* shadows, __global uint* queue,
                             __global uint* shadow_queue, volatile __global uint* counts, uint seed, uint first_pixel,
                             uint chunk, uint first_sample, uint n, uint capacity) {
  uint path = get_global_id(0);
  if (path >= n) return;
  if (path == 0) counts[0] = n; /* every path starts: the queue is the identity */
  SL_SCENE_INIT(s);
  int pixel = (int)(first_pixel + path % chunk);
  uint sample = first_sample + path / chunk;
  int w = s.cam->width;
  SampleSource ss;
  sample_source_init(&ss, seed, (uint)pixel, sample);
  CameraPath p;
  camera_path_start(&s, pixel_sample_position(&ss, pixel % w, pixel / w), &p);
  wf_store_camera_path(st, path, capacity, &p);
  SL_WF_CAM(SL_WF_CAM_RAY_O).w = as_float(pixel);
  SL_WF_CAM(SL_WF_CAM_RAY_D).w = as_float(sample);
  SplitRadiance r;
  r.direct = r.indirect = (float3)(0.0f);
  wf_store_radiance(st, path, capacity, &r);
  queue[path] = path;
}

__kernel void wf_pt_extend(SL_SCENE_PARAMS, __global float4* st, __global const uint* queue, uint n, uint capacity) {
  SL_SCENE_INIT(s);
  wf_extend(&s, st, queue, n, capacity);
}

/* One vertex of queued path `path`: the loop body of camera_path_trace up to the shadow
 * ray, and the BSDF sample that continues it. Returns what to queue (SL_WF_PUSH_*). */
inline int wf_pt_shade_path(const SceneData* s, __global float4* st, __global float4* shadows, uint path, uint seed,
                            uint capacity) {
  CameraPath p;
  wf_load_camera_path(st, path, capacity, &p);
  SplitRadiance r;
  wf_load_radiance(st, path, capacity, &r);
  Hit h = wf_load_hit(&SL_WF_CAM(SL_WF_CAM_HIT));
  const PathSelect all = path_select_all();
  if (h.tri < 0) {
    camera_path_escaped(s, &p, SL_WF_MIS, all, &r);
    wf_store_radiance(st, path, capacity, &r);
    return 0;
  }
  SurfaceHit sh;
  float3 wo, wo_l;
  bool scatters = camera_path_arrive(s, &p, &h, &sh, &wo, &wo_l, SL_WF_MIS, all, &r);
  wf_store_radiance(st, path, capacity, &r);
  if (!scatters) return 0;
  SampleSource ss;
  sample_source_init(&ss, seed, (uint)as_int(SL_WF_CAM(SL_WF_CAM_RAY_O).w), as_uint(SL_WF_CAM(SL_WF_CAM_RAY_D).w));
  camera_path_disperse(s, &ss, &p, &sh);
  int push = 0;
  ShadowQuery q;
  /* An estimate that add_split would drop anyway needs no shadow ray. */
  if (camera_path_nee(s, &ss, &p, &sh, wo, wo_l, SL_WF_MIS, all, &q) && is_valid_radiance(q.c)) {
    wf_store_shadow(shadows, path, capacity, &q);
    push |= SL_WF_PUSH_SHADOW;
  }
  if (camera_path_scatter(s, &ss, &p, &h, &sh, wo, wo_l, SL_WF_MIS, all)) {
    wf_store_camera_path(st, path, capacity, &p); /* leaves the pixel and sample lanes */
    push |= SL_WF_PUSH_NEXT;
  }
  return push;
}

/* counts[0]: paths pushed to `next`, counts[1]: shadow rays pushed to `shadow_queue`. */
SL_WF_SHADE_KERNEL(wf_pt_shade, wf_pt_shade_path)

__kernel void wf_pt_shadow(SL_SCENE_PARAMS, __global float4* st, __global const float4* shadows,
                           __global const uint* shadow_queue, uint n, uint capacity, __global float4* film_direct,
                           __global float4* film_indirect) {
  SL_SCENE_INIT(s);
  uint path;
  ShadowQuery q;
  if (!wf_queued_shadow_visible(&s, shadows, shadow_queue, n, capacity, &path, &q)) return;
  SplitRadiance r;
  wf_load_radiance(st, path, capacity, &r);
  add_split(&r, q.c, q.direct);
  wf_store_radiance(st, path, capacity, &r);
}

/* Pixel first_pixel + i of the wave: its `samples` paths (i, i + chunk, ...) summed in
 * sample order and added to the film, direct.w counting them. */
__kernel void wf_pt_finish(__global const float4* st, __global float4* film_direct, __global float4* film_indirect,
                           uint first_pixel, uint chunk, uint samples, uint capacity) {
  uint i = get_global_id(0);
  if (i >= chunk) return;
  float3 sd = (float3)(0.0f), si = (float3)(0.0f);
  for (uint k = 0; k < samples; ++k) {
    uint path = i + k * chunk;
    sd += SL_WF_CAM(SL_WF_CAM_DIRECT).xyz;
    si += SL_WF_CAM(SL_WF_CAM_INDIRECT).xyz;
  }
  film_direct[first_pixel + i] += (float4)(sd, (float)samples);
  film_indirect[first_pixel + i] += (float4)(si, 0.0f);
}
