/* Path states of the wavefront renderers in global memory (kernels/wavefront/pt.cl).
 *
 * A megakernel keeps a path's state in registers for the whole path; a wavefront renderer
 * runs each stage of every path (extend, shade, shadow) as its own kernel, so the state
 * crosses kernels through memory. A state is SL_WF_SLOTS float4 slots per path, and the
 * program is built with one of two layouts (issue 7 asks which is faster, measured in
 * bench/wavefront.sh):
 *   array of structures (default): slot f of path i at i * SL_WF_SLOTS + f, a path's
 *     fields side by side (one cache line or two per path);
 *   structure of arrays (SL_WF_SOA): slot f of path i at f * capacity + i, each field
 *     one array, so neighbouring work items read neighbouring addresses (coalesced on a
 *     GPU, one vector load per field for a vectorised CPU work-group).
 * Fields are grouped in float4s in both layouts: a float4 is what one load moves, and
 * splitting them into scalar arrays would only multiply the loads.
 *
 * Integer fields travel in the w lanes as bit patterns (as_float / as_int): only loads
 * and stores ever touch them, which keep the bits. */
#ifndef SL_WF_PATH_STATE_H
#define SL_WF_PATH_STATE_H

#include "integrators/camera_path.h"
#include "integrators/light_path.h"
#include "wavefront/layout.h"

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
  intersect_closest(s, st[wf_slot(path, SL_WF_RAY_O, SL_WF_SLOTS, capacity)].xyz,
                    st[wf_slot(path, SL_WF_RAY_D, SL_WF_SLOTS, capacity)].xyz, SL_INF, &h);
  wf_store_hit(&st[wf_slot(path, SL_WF_HIT, SL_WF_SLOTS, capacity)], &h);
}

/* ---- camera paths (PT) ---------------------------------------------------------------
 * What the path tracer (light_strategy 0) reads of CameraPath between vertices; the MIS
 * fields of the light strategy are not kept. The radiance gathered so far and the last
 * hit ride along. */
#define SL_WF_CAM_RAY_O SL_WF_RAY_O /* o, w: pixel */
#define SL_WF_CAM_RAY_D SL_WF_RAY_D /* d, w: sample index */
#define SL_WF_CAM_BETA 2    /* beta, w: eta_scale */
#define SL_WF_CAM_PREV 3    /* prev_p, w: fwd_w */
#define SL_WF_CAM_SIGMA 4   /* sigma, w: k | prev_delta << 16 */
#define SL_WF_CAM_DIRECT 5  /* radiance tagged direct so far */
#define SL_WF_CAM_INDIRECT 6
#define SL_WF_CAM_HIT SL_WF_HIT

#define SL_WF_CAM(f) st[wf_slot(path, (f), SL_WF_SLOTS, capacity)]

inline void wf_store_camera_path(__global float4* st, uint path, uint capacity, const CameraPath* p) {
  SL_WF_CAM(SL_WF_CAM_RAY_O).xyz = p->o;
  SL_WF_CAM(SL_WF_CAM_RAY_D).xyz = p->d;
  SL_WF_CAM(SL_WF_CAM_BETA) = (float4)(p->beta, p->eta_scale);
  SL_WF_CAM(SL_WF_CAM_PREV) = (float4)(p->prev_p, p->fwd_w);
  SL_WF_CAM(SL_WF_CAM_SIGMA) = (float4)(p->sigma, as_float(p->k | (p->prev_delta ? 1 << 16 : 0)));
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
  /* Not read by the path tracer's steps; set so that nothing is left undefined. */
  p->prev_ng = (float3)(0.0f);
  p->mis_a = p->cos_prev = p->dist2 = 1.0f;
  p->prev_wo = (float3)(0.0f);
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
 * What light tracing (no camera strategies) reads of LightPath between vertices. */
#define SL_WF_LIGHT_RAY_O SL_WF_RAY_O /* o, w: path index (the sample source's "pixel") */
#define SL_WF_LIGHT_RAY_D SL_WF_RAY_D /* d, w: sample index */
#define SL_WF_LIGHT_BETA 2       /* beta, w: m */
#define SL_WF_LIGHT_THROUGHPUT 3
#define SL_WF_LIGHT_SIGMA 4
#define SL_WF_LIGHT_PREV 5       /* prev_p */
#define SL_WF_LIGHT_HIT SL_WF_HIT

#define SL_WF_LIGHT(f) st[wf_slot(path, (f), SL_WF_SLOTS, capacity)]

inline void wf_store_light_path(__global float4* st, uint path, uint capacity, const LightPath* p) {
  SL_WF_LIGHT(SL_WF_LIGHT_RAY_O).xyz = p->o;
  SL_WF_LIGHT(SL_WF_LIGHT_RAY_D).xyz = p->d;
  SL_WF_LIGHT(SL_WF_LIGHT_BETA) = (float4)(p->beta, as_float(p->m));
  SL_WF_LIGHT(SL_WF_LIGHT_THROUGHPUT).xyz = p->throughput;
  SL_WF_LIGHT(SL_WF_LIGHT_SIGMA).xyz = p->sigma;
  SL_WF_LIGHT(SL_WF_LIGHT_PREV).xyz = p->prev_p;
}

inline void wf_load_light_path(__global const float4* st, uint path, uint capacity, LightPath* p) {
  float4 b = SL_WF_LIGHT(SL_WF_LIGHT_BETA);
  p->o = SL_WF_LIGHT(SL_WF_LIGHT_RAY_O).xyz;
  p->d = SL_WF_LIGHT(SL_WF_LIGHT_RAY_D).xyz;
  p->beta = b.xyz;
  p->m = as_int(b.w);
  p->throughput = SL_WF_LIGHT(SL_WF_LIGHT_THROUGHPUT).xyz;
  p->sigma = SL_WF_LIGHT(SL_WF_LIGHT_SIGMA).xyz;
  p->prev_p = SL_WF_LIGHT(SL_WF_LIGHT_PREV).xyz;
  /* Not read by light tracing's steps; set so that nothing is left undefined. */
  p->prev_ng = (float3)(0.0f);
  p->mis_b = p->cos_prev = p->dist2 = 1.0f;
  p->r0_over_f0 = 0.0f;
  p->y1_delta = p->prev_delta = 0;
  p->prev_wo = (float3)(0.0f);
}

/* ---- pending shadow rays (integrators/shadow_query.h), one per path ---------------- */
#define SL_WF_SHADOW_P 0  /* p, w: finite | direct << 1 */
#define SL_WF_SHADOW_NG 1 /* ng, w: pixel */
#define SL_WF_SHADOW_Q 2
#define SL_WF_SHADOW_C 3

#define SL_WF_SHADOW(f) sq[wf_slot(path, (f), SL_WF_SHADOW_SLOTS, capacity)]

inline void wf_store_shadow(__global float4* sq, uint path, uint capacity, const ShadowQuery* q) {
  SL_WF_SHADOW(SL_WF_SHADOW_P) = (float4)(q->p, as_float(q->finite | (q->direct ? 2 : 0)));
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
}

/* Queue compaction by atomic counters: a stage appends each path that goes on to the next
 * extend queue and each pending shadow ray to the shadow queue, so that the next stage's
 * launch covers only live work. One global atomic per work-group and queue, not per work
 * item: the group counts its own entries in local memory first (on the CPU, per-item
 * atomics on one counter shared by the cores cost more than the shading around them). The
 * order within a queue does not matter to the image, since every path's numbers come
 * from its own (pixel, sample) key; this order keeps a group's paths together, in the
 * order they came, which keeps a structure of arrays' accesses close.
 * Every work item of the group must call it (barriers); `flags`: SL_WF_PUSH_*. */
#define SL_WF_PUSH_NEXT 1
#define SL_WF_PUSH_SHADOW 2

inline void wf_push_group(__global uint* next, __global uint* shadow_queue, volatile __global uint* counts, uint path,
                          int flags, volatile __local uint* group) {
  /* group[0], group[1]: this group's entries in each queue; group[2], group[3]: where they start */
  if (get_local_id(0) == 0) group[0] = group[1] = 0;
  barrier(CLK_LOCAL_MEM_FENCE);
  uint in_next = (flags & SL_WF_PUSH_NEXT) ? atomic_inc(&group[0]) : 0;
  uint in_shadow = (flags & SL_WF_PUSH_SHADOW) ? atomic_inc(&group[1]) : 0;
  barrier(CLK_LOCAL_MEM_FENCE);
  if (get_local_id(0) == 0) {
    group[2] = group[0] ? atomic_add(&counts[0], group[0]) : 0;
    group[3] = group[1] ? atomic_add(&counts[1], group[1]) : 0;
  }
  barrier(CLK_LOCAL_MEM_FENCE);
  if (flags & SL_WF_PUSH_NEXT) next[group[2] + in_next] = path;
  if (flags & SL_WF_PUSH_SHADOW) shadow_queue[group[3] + in_shadow] = path;
}

/* A shade stage's kernel: work item j shades queued path queue[j] by SHADE_PATH, a
 * function of (scene, st, shadows, path, seed, capacity) that returns SL_WF_PUSH_*, and
 * queues what it returns. pt.cl and lt.cl declare theirs with it (one argument list for
 * the host's one driver). */
#define SL_WF_SHADE_KERNEL(NAME, SHADE_PATH)                                                                \
  __kernel void NAME(SL_SCENE_PARAMS, __global float4* st, __global float4* shadows, __global const uint* queue, \
                     uint n, __global uint* next, __global uint* shadow_queue, volatile __global uint* counts,    \
                     uint seed, uint capacity) {                                                                \
    __local uint group[4];                                                                                      \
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
  return shadow_query_unoccluded(s, q);
}

#endif
