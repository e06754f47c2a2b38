/* The MIS test (tests/unit/test_mis.cpp): IBPT's running ratios against the three
 * strategies' pdfs recomputed from whole paths. Built with SL_MIS_PROBE. */
#include "common/prelude.h"
#include "integrators/camera_path.h"
#include "integrators/light_path.h"

#if defined(SL_MIS_PROBE) && !defined(SL_SOURCE_ARRAY)
/* One IBPT sample per work item (pixel = work item), recording every contribution. */
__kernel void mis_probe_trace(SL_SCENE_PARAMS, __global float4* film_direct, __global float4* film_indirect,
                              __global float4* splat_direct, __global float4* splat_indirect, __global float4* events,
                              __global int* counts, uint seed) {
  int pixel = get_global_id(0);
  SL_SCENE_INIT(s);
  int w = s.cam->width;
  if (pixel >= w * s.cam->height) return;
  SampleSource ss;
  sample_source_init(&ss, seed, (uint)pixel, 0);
  MisProbe probe_state;
  probe_state.out = events + (size_t)pixel * SL_PROBE_EVENTS * SL_PROBE_EVENT_SIZE;
  probe_state.count = 0;
  MisProbe* probe = &probe_state;
  SplitRadiance r = camera_path_trace(&s, &ss, pixel_sample_position(&ss, pixel % w, pixel / w), 0, 0, 1, path_select_all(), probe);
  light_path_trace(&s, &ss, splat_direct, splat_indirect, 1, path_select_all(), 0, probe);
  film_direct[pixel] = (float4)(r.direct, 1.0f);
  film_indirect[pixel] = (float4)(r.indirect, 0.0f);
  counts[pixel] = probe->count;
}

/* The surface at a recorded vertex, as a ray arriving from `from` sees it. */
inline SurfaceHit probe_surface(const SceneData* s, float4 v, float3 from) {
  Hit h;
  h.tri = (int)v.x;
  h.b1 = v.y;
  h.b2 = v.z;
  const __global Triangle* t = &s->tris[h.tri];
  float3 p = f4to3(t->v0) + f4to3(t->e1) * h.b1 + f4to3(t->e2) * h.b2;
  h.t = length(p - from);
  SurfaceHit sh;
  surface_from_hit(s, &h, normalize(p - from), &sh);
  return sh;
}

/* ln of the pdf with which the BSDF at `at` samples the direction to `to`, arriving from
 * `from`; a delta vertex has pseudo pdf 1. Then the area density at `to`. */
inline float probe_log_density(const SurfaceHit* at, bool delta, float3 from, const SurfaceHit* to) {
  float3 wo = normalize(from - at->p), wi = to->p - at->p;
  float d2 = dot(wi, wi);
  wi *= rsqrt(d2);
  float pdf = delta ? 1.0f : bsdf_pdf(&at->bsdf, to_local(&at->frame, wo), to_local(&at->frame, wi));
  return log(pdf * fabs(dot(to->ng, wi)) / d2);
}

/* Per event: out[2i] = (reference weight of the implicit, explicit, light strategy, the
 * weight the integrator used), out[2i+1].x = the smallest |cos| of a segment at either
 * end (the integrators measure angles along rays that start off the surface by the ray
 * epsilon; at grazing angles those differ from the angles between vertex positions).
 * Paths are x1..xk, xk on a triangle light. */
__kernel void mis_probe_reference(SL_SCENE_PARAMS, __global const float4* events, int num_events,
                                  __global float4* out) {
  int i = get_global_id(0);
  if (i >= num_events) return;
  SL_SCENE_INIT(s);
  __global const float4* e = events + (size_t)i * SL_PROBE_EVENT_SIZE;
  int k = (int)e[0].y;
  int li = (int)e[0].w;
  SurfaceHit x[SL_PROBE_VERTS + 1]; /* x[0] unused: the camera */
  bool delta[SL_PROBE_VERTS + 1];
  float3 cam = f4to3(s.cam->position);
  float3 prev = cam;
  for (int j = 1; j <= k; ++j) {
    x[j] = probe_surface(&s, e[j], prev);
    delta[j] = e[j].w > 0.5f;
    prev = x[j].p;
  }
  const __global Light* l = &s.lights[li];
  /* Camera side: c_1 from the camera, c_j from the BSDF at x(j-1). */
  float lc[SL_PROBE_VERTS + 1];
  {
    float3 v = x[1].p - cam;
    float d2 = dot(v, v);
    v *= rsqrt(d2);
    lc[1] = log(camera_pdf_dir(s.cam, dot(v, f4to3(s.cam->forward))) * fabs(dot(x[1].ng, v)) / d2);
  }
  for (int j = 2; j <= k; ++j) lc[j] = probe_log_density(&x[j - 1], delta[j - 1], j == 2 ? cam : x[j - 2].p, &x[j]);
  float lI = 0.0f;
  for (int j = 1; j <= k; ++j) lI += lc[j];
  float lL_vertex = log(light_pdf_vertex(&s, l, (float3)(0.0f, 1.0f, 0.0f))); /* a triangle light: no direction */
  float lE = -INFINITY, lL = -INFINITY;
  if (k >= 2 && !delta[k - 1]) lE = lI - lc[k] + lL_vertex;
  if (k == 1) {
    lL = lL_vertex;
  } else if (!delta[1]) {
    float3 w = x[k - 1].p - x[k].p;
    float d2 = dot(w, w);
    w *= rsqrt(d2);
    float3 n_out = dot(x[k].ng, w) > 0.0f ? x[k].ng : -x[k].ng;
    lL = lL_vertex + log(light_emit_density(&s, l, n_out, w, d2, fabs(dot(x[k - 1].ng, w))));
    for (int j = 1; j <= k - 2; ++j) lL += probe_log_density(&x[j + 1], delta[j + 1], x[j + 2].p, &x[j]);
  }
  /* Power heuristic from logs, relative to the largest. */
  float m = fmax(lI, fmax(lE, lL));
  float pI = exp(2.0f * (lI - m)), pE = exp(2.0f * (lE - m)), pL = exp(2.0f * (lL - m));
  float sum = pI + pE + pL;
  float min_cos = 1.0f;
  for (int j = 1; j <= k; ++j) {
    float3 a = j == 1 ? cam : x[j - 1].p;
    float3 w = normalize(x[j].p - a);
    min_cos = fmin(min_cos, fabs(dot(x[j].ng, w)));
    if (j > 1) min_cos = fmin(min_cos, fabs(dot(x[j - 1].ng, w)));
  }
  out[2 * i] = (float4)(pI / sum, pE / sum, pL / sum, e[0].z);
  out[2 * i + 1] = (float4)(min_cos, 0.0f, 0.0f, 0.0f);
}
#endif
