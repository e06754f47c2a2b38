/* Path states of the wavefront renderers in global memory (kernels/wavefront/pt.cl).
 *
 * A megakernel keeps a path's state in registers for the whole path; a wavefront renderer
 * runs each stage of every path (extend, shade, shadow) as its own kernel, so the state
 * crosses kernels through memory. A state is SL_WF_PATH_SLOTS float4 slots per path, and the
 * program is built with one of two layouts (issue 7 asks which is faster, measured in
 * bench/wavefront.sh):
 *   array of structures (default): slot f of path i at i * SL_WF_PATH_SLOTS + f, a path's
 *     fields side by side (one cache line or two per path);
 *   structure of arrays (SL_WF_SOA): slot f of path i at f * capacity + i, each field
 *     one array, so neighbouring work items read neighbouring addresses (coalesced on a
 *     GPU, one vector load per field for a vectorised CPU work-group).
 * Fields are grouped in float4s in both layouts: a float4 is what one load moves, and
 * splitting them into scalar arrays would only multiply the loads.
 *
 * Integer fields travel in the w lanes as bit patterns (as_float / as_int): only loads
 * and stores ever touch them, which keep the bits.
 *
 * Built with SL_WF_IBPT, the same stages run IBPT's two sub-paths (src/render/wavefront.cpp
 * runs a camera wave of pt.cl and a light wave of lt.cl over the same pixel samples): the
 * path steps then get the flag that adds the light strategy to the camera side's MIS and
 * the camera strategies to the light side's (SL_WF_MIS), and a path's state grows by what
 * those weights read of the vertex before the current one (SL_WF_IBPT_SLOTS in all). A
 * build define rather than a kernel argument: the flag is a compile-time constant at every
 * path step, as in the megakernels, so that PT and LT compile without the MIS code. */
#ifndef SL_WF_PATH_STATE_H
#define SL_WF_PATH_STATE_H

#include "integrators/camera_path.h"
#include "integrators/light_path.h"
#include "wavefront/layout.h"

#ifdef SL_WF_IBPT
#define SL_WF_MIS 1 /* light_strategy of the camera steps, camera_strategies of the light steps */
#ifdef SL_WF_MMLT
#define SL_WF_PATH_SLOTS SL_WF_MMLT_SLOTS /* kernels/wavefront/mmlt.cl: a slot more */
#else
#define SL_WF_PATH_SLOTS SL_WF_IBPT_SLOTS
#endif
#else
#define SL_WF_MIS 0
#define SL_WF_PATH_SLOTS SL_WF_SLOTS
#endif

inline size_t wf_slot(uint path, int field, uint slots, uint capacity) {
#ifdef SL_WF_SOA
  return (size_t)field * capacity + path;
#else
  return (size_t)path * slots + (size_t)field;
#endif
}

/* Both kinds of path keep their next ray in slots 0 and 1 (the w lanes: the sample
 * source's key) and the hit it found in slot 7, so one extend stage serves both. */
#define SL_WF_RAY_O 0
#define SL_WF_RAY_D 1
#define SL_WF_HIT 7

inline void wf_store_hit(__global float4* slot, const Hit* h) { *slot = (float4)(h->t, h->b1, h->b2, as_float(h->tri)); }

inline Hit wf_load_hit(__global const float4* slot) {
  float4 v = *slot;
  Hit h;
  h.t = v.x;
  h.b1 = v.y;
  h.b2 = v.z;
  h.tri = as_int(v.w);
  return h;
}

/* The extend stage: the closest hit of queued path j's ray (tri = -1: it left the scene). */
inline void wf_extend(const SceneData* s, __global float4* st, __global const uint* queue, uint n, uint capacity) {
  uint j = get_global_id(0);
  if (j >= n) return;
  uint path = queue[j];
  Hit h;
  intersect_closest(s, st[wf_slot(path, SL_WF_RAY_O, SL_WF_PATH_SLOTS, capacity)].xyz,
                    st[wf_slot(path, SL_WF_RAY_D, SL_WF_PATH_SLOTS, capacity)].xyz, SL_INF, &h);
  wf_store_hit(&st[wf_slot(path, SL_WF_HIT, SL_WF_PATH_SLOTS, capacity)], &h);
}

/* ---- IBPT's MIS state (SL_WF_IBPT) ---------------------------------------------------
 * What the running ratios of mis.h read of the vertex before the current one, the same
 * fields in CameraPath and LightPath: its BSDF and frame (prev.bsdf, prev.frame), the
 * direction back from it (prev.wo), its geometric normal, |cos| and squared length of the
 * segment that left it (cos_prev, dist2), and the running ratio (mis_a or mis_b). Kept
 * whole, bit for bit, so that the weights are the megakernel's; rebuilding that surface
 * from its hit instead would save 8 slots at the price of a second surface_from_hit
 * (textures included) per bounce. Slots 8..15 of both kinds of path:
 *   8 base, spec_weight     9 spec_f0, metallic     10 alpha, ior, transmission, clearcoat
 *   11 frame t, cc_alpha    12 frame b, thin        13 frame n, cos_prev
 *   14 prev.wo, dist2       15 prev_ng, ratio
 * and, written and read only by programs with anisotropy or sheen (after slot 16):
 *   17 sheen, sheen_alpha   18 alpha_y */
#define SL_WF_MIS_VERTEX 8
#define SL_WF_MIS_VERTEX_MORE 17
#define SL_WF_MIS_MORE SL_BSDF_EXTENDED

/* Every member of BsdfParams and Frame is in the list above: a field added
 * to either changes its size, and these lines stop the build until the record holds it. */
typedef char sl_wf_mis_vertex_holds_every_bsdf_field[sizeof(BsdfParams) == (SL_BSDF_EXTENDED ? 96 : 64) ? 1 : -1];
typedef char sl_wf_mis_vertex_holds_every_frame_field[sizeof(Frame) == 48 ? 1 : -1];

#define SL_WF_MV(i) st[wf_slot(path, SL_WF_MIS_VERTEX + (i), SL_WF_PATH_SLOTS, capacity)]

inline void wf_store_mis_vertex(__global float4* st, uint path, uint capacity, const BsdfParams* b, const Frame* f,
                                float3 wo, float3 ng, float cos_prev, float dist2, float ratio) {
  SL_WF_MV(0) = (float4)(b->base, b->spec_weight);
  SL_WF_MV(1) = (float4)(b->spec_f0, b->metallic);
  SL_WF_MV(2) = (float4)(b->alpha, b->ior, b->transmission, b->clearcoat);
  SL_WF_MV(3) = (float4)(f->t, b->cc_alpha);
  SL_WF_MV(4) = (float4)(f->b, as_float(b->thin));
  SL_WF_MV(5) = (float4)(f->n, cos_prev);
  SL_WF_MV(6) = (float4)(wo, dist2);
  SL_WF_MV(7) = (float4)(ng, ratio);
#if SL_WF_MIS_MORE
  SL_WF_MV(SL_WF_MIS_VERTEX_MORE - SL_WF_MIS_VERTEX) = (float4)(b->sheen, b->sheen_alpha);
  SL_WF_MV(SL_WF_MIS_VERTEX_MORE + 1 - SL_WF_MIS_VERTEX) = (float4)(b->alpha_y, 0.0f, 0.0f, 0.0f);
#endif
}

inline void wf_load_mis_vertex(__global const float4* st, uint path, uint capacity, BsdfParams* b, Frame* f,
                               float3* wo, float3* ng, float* cos_prev, float* dist2, float* ratio) {
  float4 v0 = SL_WF_MV(0), v1 = SL_WF_MV(1), v2 = SL_WF_MV(2), v3 = SL_WF_MV(3);
  float4 v4 = SL_WF_MV(4), v5 = SL_WF_MV(5), v6 = SL_WF_MV(6), v7 = SL_WF_MV(7);
  b->base = v0.xyz;
  b->spec_weight = v0.w;
  b->spec_f0 = v1.xyz;
  b->metallic = v1.w;
  b->alpha = v2.x;
  b->ior = v2.y;
  b->transmission = v2.z;
  b->clearcoat = v2.w;
  f->t = v3.xyz;
  b->cc_alpha = v3.w;
  f->b = v4.xyz;
  b->thin = as_int(v4.w);
  f->n = v5.xyz;
  *cos_prev = v5.w;
  *wo = v6.xyz;
  *dist2 = v6.w;
  *ng = v7.xyz;
  *ratio = v7.w;
#if SL_WF_MIS_MORE
  float4 v8 = SL_WF_MV(SL_WF_MIS_VERTEX_MORE - SL_WF_MIS_VERTEX);
  b->sheen = v8.xyz;
  b->sheen_alpha = v8.w;
  b->alpha_y = SL_WF_MV(SL_WF_MIS_VERTEX_MORE + 1 - SL_WF_MIS_VERTEX).x;
#endif
}

#undef SL_WF_MV

/* ---- camera paths (PT) ---------------------------------------------------------------
 * What the path tracer (light_strategy 0) reads of CameraPath between vertices, and with
 * SL_WF_IBPT the MIS fields of the light strategy (slots 8..15). The radiance gathered so
 * far and the last hit ride along. */
#define SL_WF_CAM_RAY_O SL_WF_RAY_O /* o, w: pixel */
#define SL_WF_CAM_RAY_D SL_WF_RAY_D /* d, w: sample index */
#define SL_WF_CAM_BETA 2    /* beta, w: eta_scale */
#define SL_WF_CAM_PREV 3    /* prev_p, w: fwd_w */
#define SL_WF_CAM_SIGMA 4   /* sigma, w: k | prev_delta << 16 | dispersed << 17 */
#define SL_WF_CAM_DIRECT 5  /* radiance tagged direct so far */
#define SL_WF_CAM_INDIRECT 6
#define SL_WF_CAM_HIT SL_WF_HIT

#define SL_WF_CAM(f) st[wf_slot(path, (f), SL_WF_PATH_SLOTS, capacity)]

inline void wf_store_camera_path(__global float4* st, uint path, uint capacity, const CameraPath* p) {
  SL_WF_CAM(SL_WF_CAM_RAY_O).xyz = p->o;
  SL_WF_CAM(SL_WF_CAM_RAY_D).xyz = p->d;
  SL_WF_CAM(SL_WF_CAM_BETA) = (float4)(p->beta, p->eta_scale);
  SL_WF_CAM(SL_WF_CAM_PREV) = (float4)(p->prev_p, p->fwd_w);
  SL_WF_CAM(SL_WF_CAM_SIGMA) =
      (float4)(p->sigma, as_float(p->k | (p->prev_delta ? 1 << 16 : 0) | (p->dispersed ? 1 << 17 : 0)));
#if SL_WF_MIS
  /* At the first vertex prev.bsdf and prev.frame are not set yet (camera_path_start leaves
   * them, as the megakernel does): their bits travel unread until the first scatter. */
  wf_store_mis_vertex(st, path, capacity, &p->prev.bsdf, &p->prev.frame, p->prev.wo, p->prev_ng, p->cos_prev,
                      p->dist2, p->mis_a);
#endif
}

inline void wf_load_camera_path(__global const float4* st, uint path, uint capacity, CameraPath* p) {
  float4 o = SL_WF_CAM(SL_WF_CAM_RAY_O), d = SL_WF_CAM(SL_WF_CAM_RAY_D), b = SL_WF_CAM(SL_WF_CAM_BETA);
  float4 pp = SL_WF_CAM(SL_WF_CAM_PREV), sg = SL_WF_CAM(SL_WF_CAM_SIGMA);
  p->o = o.xyz;
  p->d = d.xyz;
  p->beta = b.xyz;
  p->eta_scale = b.w;
  p->prev_p = pp.xyz;
  p->fwd_w = pp.w;
  p->sigma = sg.xyz;
  int kd = as_int(sg.w);
  p->k = kd & 0xffff;
  p->prev_delta = (kd >> 16) & 1;
  p->dispersed = (kd >> 17) & 1;
#if SL_WF_MIS
  wf_load_mis_vertex(st, path, capacity, &p->prev.bsdf, &p->prev.frame, &p->prev.wo, &p->prev_ng, &p->cos_prev,
                     &p->dist2, &p->mis_a);
#else
  /* Not read by the path tracer's steps; set so that nothing is left undefined. */
  p->prev_ng = (float3)(0.0f);
  p->mis_a = p->cos_prev = p->dist2 = 1.0f;
  p->prev.wo = (float3)(0.0f);
#endif
}

inline void wf_load_radiance(__global const float4* st, uint path, uint capacity, SplitRadiance* r) {
  r->direct = SL_WF_CAM(SL_WF_CAM_DIRECT).xyz;
  r->indirect = SL_WF_CAM(SL_WF_CAM_INDIRECT).xyz;
}

inline void wf_store_radiance(__global float4* st, uint path, uint capacity, const SplitRadiance* r) {
  SL_WF_CAM(SL_WF_CAM_DIRECT) = (float4)(r->direct, 0.0f);
  SL_WF_CAM(SL_WF_CAM_INDIRECT) = (float4)(r->indirect, 0.0f);
}

/* ---- light paths (LT) -----------------------------------------------------------------
 * What light tracing (no camera strategies) reads of LightPath between vertices; with
 * SL_WF_IBPT also what the camera strategies' weights read: the MIS record (slots 8..15),
 * the w lanes marked "IBPT", and of the emission record what light_path_arrive and
 * light_path_connect read after the start (the light, its type, its face and its vertex
 * density; the rest is used up by light_path_connect_emitter in the generate stage). */
#define SL_WF_LIGHT_RAY_O SL_WF_RAY_O /* o, w: path index (the sample source's "pixel") */
#define SL_WF_LIGHT_RAY_D SL_WF_RAY_D /* d, w: sample index */
#define SL_WF_LIGHT_BETA 2       /* beta, w: m | dispersed << 16 */
#define SL_WF_LIGHT_THROUGHPUT 3 /* throughput, w (IBPT): r0_over_f0 */
#define SL_WF_LIGHT_SIGMA 4      /* sigma, w (IBPT): e.index */
#define SL_WF_LIGHT_PREV 5       /* prev_p, w (IBPT): e.type | y1_delta << 8 | prev_delta << 9 */
#define SL_WF_LIGHT_HIT SL_WF_HIT
#define SL_WF_LIGHT_EMISSION 16  /* IBPT: e.n, e.pdf_vertex */

#define SL_WF_LIGHT(f) st[wf_slot(path, (f), SL_WF_PATH_SLOTS, capacity)]

inline void wf_store_light_path(__global float4* st, uint path, uint capacity, const LightPath* p) {
  SL_WF_LIGHT(SL_WF_LIGHT_RAY_O).xyz = p->o;
  SL_WF_LIGHT(SL_WF_LIGHT_RAY_D).xyz = p->d;
  SL_WF_LIGHT(SL_WF_LIGHT_BETA) = (float4)(p->beta, as_float(p->m | (p->dispersed ? 1 << 16 : 0)));
#if SL_WF_MIS
  SL_WF_LIGHT(SL_WF_LIGHT_THROUGHPUT) = (float4)(p->throughput, p->r0_over_f0);
  SL_WF_LIGHT(SL_WF_LIGHT_SIGMA) = (float4)(p->sigma, as_float(p->e.index));
  int flags = p->e.type | (p->y1_delta ? 1 << 8 : 0) | (p->prev_delta ? 1 << 9 : 0);
  SL_WF_LIGHT(SL_WF_LIGHT_PREV) = (float4)(p->prev_p, as_float(flags));
  SL_WF_LIGHT(SL_WF_LIGHT_EMISSION) = (float4)(p->e.n, p->e.pdf_vertex);
  /* As on the camera side, prev.bsdf and prev.frame travel unset until the first scatter. */
  wf_store_mis_vertex(st, path, capacity, &p->prev.bsdf, &p->prev.frame, p->prev.wo, p->prev_ng, p->cos_prev,
                      p->dist2, p->mis_b);
#else
  SL_WF_LIGHT(SL_WF_LIGHT_THROUGHPUT).xyz = p->throughput;
  SL_WF_LIGHT(SL_WF_LIGHT_SIGMA).xyz = p->sigma;
  SL_WF_LIGHT(SL_WF_LIGHT_PREV).xyz = p->prev_p;
#endif
}

inline void wf_load_light_path(__global const float4* st, uint path, uint capacity, LightPath* p) {
  float4 b = SL_WF_LIGHT(SL_WF_LIGHT_BETA);
  p->o = SL_WF_LIGHT(SL_WF_LIGHT_RAY_O).xyz;
  p->d = SL_WF_LIGHT(SL_WF_LIGHT_RAY_D).xyz;
  p->beta = b.xyz;
  p->m = as_int(b.w) & 0xffff;
  p->dispersed = (as_int(b.w) >> 16) & 1;
  p->throughput = SL_WF_LIGHT(SL_WF_LIGHT_THROUGHPUT).xyz;
  p->sigma = SL_WF_LIGHT(SL_WF_LIGHT_SIGMA).xyz;
#if SL_WF_MIS
  float4 t = SL_WF_LIGHT(SL_WF_LIGHT_THROUGHPUT), sg = SL_WF_LIGHT(SL_WF_LIGHT_SIGMA);
  float4 pp = SL_WF_LIGHT(SL_WF_LIGHT_PREV), en = SL_WF_LIGHT(SL_WF_LIGHT_EMISSION);
  int flags = as_int(pp.w);
  p->throughput = t.xyz;
  p->r0_over_f0 = t.w;
  p->sigma = sg.xyz;
  p->prev_p = pp.xyz;
  p->y1_delta = (flags >> 8) & 1;
  p->prev_delta = (flags >> 9) & 1;
  p->e.index = as_int(sg.w);
  p->e.type = flags & 0xff;
  p->e.n = en.xyz;
  p->e.pdf_vertex = en.w;
  /* The emission's start, direction, weight and direction density were used up at the
   * start; set so that nothing is left undefined. */
  p->e.p = p->e.w = p->e.beta = (float3)(0.0f);
  p->e.b = (float2)(0.0f);
  p->e.pdf_dir = 0.0f;
  wf_load_mis_vertex(st, path, capacity, &p->prev.bsdf, &p->prev.frame, &p->prev.wo, &p->prev_ng, &p->cos_prev,
                     &p->dist2, &p->mis_b);
#else
  p->throughput = SL_WF_LIGHT(SL_WF_LIGHT_THROUGHPUT).xyz;
  p->sigma = SL_WF_LIGHT(SL_WF_LIGHT_SIGMA).xyz;
  p->prev_p = SL_WF_LIGHT(SL_WF_LIGHT_PREV).xyz;
  /* Not read by light tracing's steps; set so that nothing is left undefined. */
  p->prev_ng = (float3)(0.0f);
  p->mis_b = p->cos_prev = p->dist2 = 1.0f;
  p->r0_over_f0 = 0.0f;
  p->y1_delta = p->prev_delta = 0;
  p->prev.wo = (float3)(0.0f);
#endif
}

/* ---- pending shadow rays (integrators/shadow_query.h), one per path ---------------- */
#define SL_WF_SHADOW_P 0  /* p, w: finite | direct << 1 */
#define SL_WF_SHADOW_NG 1 /* ng, w: pixel */
#define SL_WF_SHADOW_Q 2
#define SL_WF_SHADOW_C 3

#define SL_WF_SHADOW(f) sq[wf_slot(path, (f), SL_WF_SHADOW_SLOTS, capacity)]

inline void wf_store_shadow(__global float4* sq, uint path, uint capacity, const ShadowQuery* q) {
  SL_WF_SHADOW(SL_WF_SHADOW_P) = (float4)(q->p, as_float(q->finite | (q->direct ? 2 : 0) | (q->passes << 2)));
  SL_WF_SHADOW(SL_WF_SHADOW_NG) = (float4)(q->ng, as_float(q->pixel));
  SL_WF_SHADOW(SL_WF_SHADOW_Q).xyz = q->q;
  SL_WF_SHADOW(SL_WF_SHADOW_C).xyz = q->c;
}

inline void wf_load_shadow(__global const float4* sq, uint path, uint capacity, ShadowQuery* q) {
  float4 p = SL_WF_SHADOW(SL_WF_SHADOW_P), ng = SL_WF_SHADOW(SL_WF_SHADOW_NG);
  int flags = as_int(p.w);
  q->p = p.xyz;
  q->ng = ng.xyz;
  q->pixel = as_int(ng.w);
  q->q = SL_WF_SHADOW(SL_WF_SHADOW_Q).xyz;
  q->c = SL_WF_SHADOW(SL_WF_SHADOW_C).xyz;
  q->finite = flags & 1;
  q->direct = (flags >> 1) & 1;
  q->passes = flags >> 2;
}

/* Queue compaction by atomic counters: a stage appends each path that goes on to the next
 * extend queue and each pending shadow ray to the shadow queue, so that the next stage's
 * launch covers only live work. One global atomic per work-group and queue, not per work
 * item: the group counts its own entries in local memory first (on the CPU, per-item
 * atomics on one counter shared by the cores cost more than the shading around them). The
 * order within a queue does not matter to the image, since every path's numbers come
 * from its own key; this order keeps a group's paths together, in the order they came,
 * which keeps a structure of arrays' accesses close.
 *
 * wf_push_queues appends `path` to queue[q] for every bit q set in `flags` (at most
 * SL_WF_MAX_QUEUES queues), counted by counts[counter[q]]; `group` is the work-group's
 * __local uint[SL_WF_GROUP_SLOTS]. Every work item of the group must call it (barriers). */
#define SL_WF_MAX_QUEUES 4
#define SL_WF_GROUP_SLOTS (2 * SL_WF_MAX_QUEUES)

inline void wf_push_queues(__global uint* const* queue, const uint* counter, int queues, volatile __global uint* counts,
                           uint path, int flags, volatile __local uint* group) {
  /* group[q]: this group's entries in queue q; group[SL_WF_MAX_QUEUES + q]: where they start */
  if (get_local_id(0) == 0)
    for (int q = 0; q < queues; ++q) group[q] = 0;
  barrier(CLK_LOCAL_MEM_FENCE);
  uint slot[SL_WF_MAX_QUEUES];
  for (int q = 0; q < queues; ++q) slot[q] = (flags >> q) & 1 ? atomic_inc(&group[q]) : 0;
  barrier(CLK_LOCAL_MEM_FENCE);
  if (get_local_id(0) == 0)
    for (int q = 0; q < queues; ++q)
      group[SL_WF_MAX_QUEUES + q] = group[q] ? atomic_add(&counts[counter[q]], group[q]) : 0;
  barrier(CLK_LOCAL_MEM_FENCE);
  for (int q = 0; q < queues; ++q)
    if ((flags >> q) & 1) queue[q][group[SL_WF_MAX_QUEUES + q] + slot[q]] = path;
}

/* PT's and LT's two queues: SL_WF_PUSH_NEXT (counts[0]) and SL_WF_PUSH_SHADOW (counts[1]),
 * either or both. */
#define SL_WF_PUSH_NEXT 1
#define SL_WF_PUSH_SHADOW 2

inline void wf_push_group(__global uint* next, __global uint* shadow_queue, volatile __global uint* counts, uint path,
                          int flags, volatile __local uint* group) {
  __global uint* const queue[2] = {next, shadow_queue};
  const uint counter[2] = {0, 1};
  wf_push_queues(queue, counter, 2, counts, path, flags, group);
}

/* A shade stage's kernel: work item j shades queued path queue[j] by SHADE_PATH, a
 * function of (scene, st, shadows, path, seed, capacity) that returns SL_WF_PUSH_*, and
 * queues what it returns. pt.cl and lt.cl declare theirs with it (one argument list for
 * the host's one driver). */
#define SL_WF_SHADE_KERNEL(NAME, SHADE_PATH)                                                                \
  __kernel void NAME(SL_SCENE_PARAMS, __global float4* st, __global float4* shadows, __global const uint* queue, \
                     uint n, __global uint* next, __global uint* shadow_queue, volatile __global uint* counts,    \
                     uint seed, uint capacity) {                                                                \
    __local uint group[SL_WF_GROUP_SLOTS];                                                                      \
    uint j = get_global_id(0);                                                                                  \
    uint path = j < n ? queue[j] : 0;                                                                           \
    int push = 0;                                                                                               \
    if (j < n) {                                                                                                \
      SL_SCENE_INIT(s);                                                                                         \
      push = SHADE_PATH(&s, st, shadows, path, seed, capacity);                                                 \
    }                                                                                                           \
    wf_push_group(next, shadow_queue, counts, path, push, group);                                               \
  }

/* The shadow stage: whether queued shadow ray j (of n) reaches its target; *path and *q
 * are the path it belongs to and its record. */
inline bool wf_queued_shadow_visible(const SceneData* s, __global const float4* shadows,
                                     __global const uint* shadow_queue, uint n, uint capacity, uint* path,
                                     ShadowQuery* q) {
  uint j = get_global_id(0);
  if (j >= n) return false;
  *path = shadow_queue[j];
  wf_load_shadow(shadows, *path, capacity, q);
  return shadow_query_resolve(s, q);
}

#endif
