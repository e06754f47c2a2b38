/* Wavefront MMLT (SELMLT_KERNELS=wavefront; src/render/mmlt_wavefront.cpp): the mutations
 * of kernels/mmlt.cl's mmlt_mutate with each proposal's path traced by stage kernels, in
 * queues by stage and by kind of sub-path:
 *
 *   wf_mmlt_begin         each chain's mutations for this launch counted, its first
 *                         proposal started
 *   wf_mmlt_step          every complete proposal (those that end in a shadow ray have it
 *                         tested first: the explicit strategy's next-event ray, the light
 *                         strategy's ray to the camera): the Metropolis step (accept or
 *                         reject, splats: integrators/mmlt_chain.h), then the chain's
 *                         next proposal started
 *   wf_mmlt_extend        closest hits of the camera and the light queue in one launch
 *   wf_mmlt_shade_camera  one vertex of the camera sub-paths (implicit and explicit
 *   wf_mmlt_shade_light   strategies) / of the light sub-paths (light strategy)
 *
 * A proposal is started as a camera or a light sub-path (its strategy is one of its
 * coordinates, integrators/mmlt_path.h) and stays that kind to the end, so camera and
 * light paths wait in separate queues and each shade kernel runs one kind's code over
 * all its work items: the next-path queues hold the camera paths in [0, capacity) and the
 * light paths in [capacity, 2 capacity). A chain whose proposal completes starts its next
 * one in the same pass (path regeneration): no chain waits for the others' paths to end.
 * The tail that remains is the chains' own: a launch lasts as many passes as its slowest
 * chain needs, `mutations` times its paths' vertices, while the short chains finish early
 * (bench/results/wavefront.md, "MMLT: megakernel against wavefront").
 *
 * One chain has one proposal in flight, so work item = chain index = path index. The
 * chain record does not change until its step, so each stage rebuilds the proposal's
 * sample source from it (mmlt_proposal: the numbers are keyed by the proposal count; the
 * coordinates are mutated as they are read and read again as they are). The steps are
 * the megakernel's own functions in the megakernel's order: at one seed each chain takes
 * the megakernel's steps, and the films differ only in the order of their atomic sums.
 *
 * The path state is IBPT's (wavefront/path_state.h, SL_WF_IBPT: MMLT's sub-paths carry
 * the MIS weights of all strategies) and one slot more, the proposal's contribution so far
 * (rgb, pixel); the w lane of slot 0, which carries the sample key in pt.cl and lt.cl,
 * holds the chain's mutations left in this launch. */
#include "common/prelude.h"
#include "wavefront/path_state.h"
#include "integrators/mmlt_chain.h"

#if !defined(SL_SOURCE_PSS) || !defined(SL_WF_IBPT) || !defined(SL_WF_MMLT)
#error "build wavefront/mmlt.cl with SL_SOURCE_PSS, SL_WF_IBPT and SL_WF_MMLT"
#endif

/* Queues a path can go to next (each with its counter, SL_WF_COUNT_*). */
#define SL_WF_TO_CAMERA 0 /* the camera extend queue */
#define SL_WF_TO_LIGHT 1  /* the light extend queue */
#define SL_WF_TO_SHADOW 2 /* its shadow ray, then the step kernel */
#define SL_WF_TO_DONE 3   /* complete: the step kernel */
#define SL_WF_TO_NOWHERE -1

#define SL_WF_MMLT_RESULT SL_WF_IBPT_SLOTS
#define SL_WF_MMLT_LEFT SL_WF_RAY_O /* w lane */
#define SL_WF_SLOT(f) st[wf_slot(path, (f), SL_WF_PATH_SLOTS, capacity)]

inline PathContribution wf_mmlt_load_result(__global const float4* st, uint path, uint capacity) {
  float4 v = SL_WF_SLOT(SL_WF_MMLT_RESULT);
  PathContribution pc;
  pc.c = v.xyz;
  pc.pixel = as_int(v.w);
  return pc;
}

inline void wf_mmlt_store_result(__global float4* st, uint path, uint capacity, float3 c, int pixel) {
  SL_WF_SLOT(SL_WF_MMLT_RESULT) = (float4)(c, as_float(pixel));
}

/* The queue counters (SL_WF_COUNT_*, wavefront/layout.h) stay on the device, where every
 * kernel reads its queue's length: the host reads them once per pass and enqueues the
 * pass's four kernels without waiting in between, each over a bound on its queue
 * (src/render/mmlt_wavefront.cpp). */

/* Appends each work item's path to the queue `to` names (SL_WF_TO_*, at most one): the
 * camera or light half of `next` (counters next_counter, next_counter + 1), `shadow_queue`
 * (its counter shadow_counter) or `done_queue` (wf_push_queues, wavefront/path_state.h).
 * Every work item of the group calls it. */
inline void wf_mmlt_push(__global uint* next, __global uint* shadow_queue, __global uint* done_queue,
                         volatile __global uint* counts, uint next_counter, uint shadow_counter, uint capacity,
                         uint path, int to, volatile __local uint* group) {
  __global uint* const queue[4] = {next, next + capacity, shadow_queue, done_queue};
  const uint counter[4] = {next_counter, next_counter + 1, shadow_counter, SL_WF_COUNT_DONE};
  wf_push_queues(queue, counter, 4, counts, path, to >= 0 ? 1 << to : 0, group);
}

/* The arguments every pushing kernel takes: the queues it fills (next, shadow_queue), the
 * step queue, the counters, the pass. */
#define SL_WF_MMLT_QUEUES                                                                                     \
  __global uint *next, __global uint *shadow_queue, __global uint *done_queue, volatile __global uint *counts, \
      uint cur, uint capacity
/* `group` is each such kernel's __local uint group[SL_WF_GROUP_SLOTS], declared at its outermost scope. */
#define SL_WF_MMLT_PUSH(NEXT_COUNTER, SHADOW_COUNTER, PATH, TO) \
  wf_mmlt_push(next, shadow_queue, done_queue, counts, NEXT_COUNTER, SHADOW_COUNTER, capacity, PATH, TO, group)

/* Chain c's current proposal: its numbers and its sample source. */
inline MmltProposal wf_mmlt_source(__global const MmltChain* chains, __global PssCoord* coords, uint c,
                                   float large_step, float sigma, MmltChain* ch, SampleSource* ss) {
  *ch = chains[c];
  int stride;
  __global PssCoord* x = mmlt_chain_coords(coords, ch, &stride);
  MmltProposal pr = mmlt_proposal(ch, large_step);
  mmlt_proposal_source(ss, x, stride, ch, pr, sigma);
  return pr;
}

/* Chain c's current proposal's sample source, and the length and strategy its path is
 * restricted to: what every shade stage starts from. */
inline PathSelect wf_mmlt_selected(__global const MmltChain* chains, __global PssCoord* coords, uint c,
                                   float large_step, float sigma, SampleSource* ss) {
  MmltChain ch;
  wf_mmlt_source(chains, coords, c, large_step, sigma, &ch, ss);
  return mmlt_path_select(ss, ch.length);
}

/* Starts chain ch's proposal (source ss) as path `path`, as mmlt_path_contribution starts
 * it: a camera sub-path through a film position uniform on the film, or a light
 * sub-path, whose first connection (the emitter seen by the camera) is the whole path of
 * a chain of length 1. Returns the queue it goes to. */
inline int wf_mmlt_start(const SceneData* s, __global float4* st, __global float4* shadows, uint path, uint capacity,
                         const MmltChain* ch, SampleSource* ss) {
  PathSelect sel = mmlt_path_select(ss, ch->length);
  if (sel.strategy == SL_STRATEGY_LIGHT) {
    wf_mmlt_store_result(st, path, capacity, (float3)(0.0f), -1);
    LightPath p;
    if (!light_path_start(s, ss, &p)) return SL_WF_TO_DONE;
    ShadowQuery q;
    /* Only a path of length 1 makes this connection; it needs no more vertices. */
    if (light_path_connect_emitter(s, &p, 1, sel, &q) && is_valid_radiance(q.c) && !is_black(q.c)) {
      wf_store_shadow(shadows, path, capacity, &q);
      return SL_WF_TO_SHADOW;
    }
    if (sel.length == 1) return SL_WF_TO_DONE;
    wf_store_light_path(st, path, capacity, &p);
    return SL_WF_TO_LIGHT;
  }
  int pixel;
  float2 film = mmlt_film_position(s, ss, &pixel);
  wf_mmlt_store_result(st, path, capacity, (float3)(0.0f), pixel);
  CameraPath p;
  camera_path_start(s, film, &p);
  wf_store_camera_path(st, path, capacity, &p);
  return SL_WF_TO_CAMERA;
}

/* mutations: this launch's per chain (mmlt_chain_mutations); the first proposal of every
 * chain with any to make. */
__kernel void wf_mmlt_begin(SL_SCENE_PARAMS, __global const MmltChain* chains, __global PssCoord* coords,
                            __global float4* st, __global float4* shadows, __global const float* length_duty,
                            uint num_chains, uint mutations, float large_step, float sigma, SL_WF_MMLT_QUEUES) {
  __local uint group[SL_WF_GROUP_SLOTS];
  uint c = get_global_id(0);
  int to = SL_WF_TO_NOWHERE;
  if (c < num_chains) {
    SL_SCENE_INIT(s);
    uint path = c;
    MmltChain ch;
    SampleSource ss;
    wf_mmlt_source(chains, coords, c, large_step, sigma, &ch, &ss);
    uint left = mmlt_chain_mutations(&ch, mutations, length_duty[ch.length]);
    SL_WF_SLOT(SL_WF_MMLT_LEFT).w = as_float(left);
    if (left > 0) to = wf_mmlt_start(&s, st, shadows, path, capacity, &ch, &ss);
  }
  SL_WF_MMLT_PUSH(SL_WF_COUNT_NEXT(0), SL_WF_COUNT_SHADOW(0), c, to);
}

/* Every complete proposal: first the n_shadow waiting for a shadow ray (shadow_in, this
 * pass's shadow queue: the explicit strategy's next-event ray or the light strategy's ray
 * to the camera; the proposal's value counts if it reaches its target), then the n_done
 * of done_queue. Each
 * takes its Metropolis step, and its chain starts the next proposal while it has
 * mutations left; a proposal that is complete at its start (a light sub-path with no
 * emission) is stepped at once. The last step splats the chain's pending weight, as the
 * megakernel does at the end of a launch. The shadow rays are tested here rather than
 * by a kernel of their own because a proposal's step is all that follows them: one
 * launch and one trip of the result through memory fewer per pass. New shadow rays go to
 * shadow_queue (the other of the host's two). */
__kernel void wf_mmlt_step(SL_SCENE_PARAMS, __global MmltChain* chains, __global PssCoord* coords, __global float4* st,
                           __global float4* shadows, __global const float* importance,
                           __global const float* length_scale, __global const float* length_mis,
                           __global float4* splat_direct, __global float4* splat_indirect,
                           __global float4* odd_splat_direct, __global float4* odd_splat_indirect,
                           __global const uint* shadow_in, float large_step, float sigma, SL_WF_MMLT_QUEUES) {
  __local uint group[SL_WF_GROUP_SLOTS];
  const uint j = get_global_id(0);
  const uint n_shadow = counts[SL_WF_COUNT_SHADOW(cur)], n_done = counts[SL_WF_COUNT_DONE];
  const bool shadowed = j < n_shadow, live = j < n_shadow + n_done;
  const uint path = shadowed ? shadow_in[j] : live ? done_queue[j - n_shadow] : 0;
  int to = SL_WF_TO_NOWHERE;
  if (live) {
    SL_SCENE_INIT(s);
    if (shadowed) {
      ShadowQuery q;
      wf_load_shadow(shadows, path, capacity, &q);
      if (shadow_query_resolve(&s, &q)) {
        PathContribution pc = wf_mmlt_load_result(st, path, capacity);
        wf_mmlt_store_result(st, path, capacity, pc.c + q.c, q.pixel);
      }
    }
    const uint c = path;
    MmltChain ch;
    SampleSource ss;
    MmltProposal pr = wf_mmlt_source(chains, coords, c, large_step, sigma, &ch, &ss);
    __global float4* film = mmlt_chain_film(&ch, (int)c, splat_direct, splat_indirect, odd_splat_direct,
                                            odd_splat_indirect);
    const float scale = length_scale[ch.length], mis = length_mis[ch.length];
    uint left = as_uint(SL_WF_SLOT(SL_WF_MMLT_LEFT).w);
    for (;;) {
      PathContribution y = mmlt_path_finish(wf_mmlt_load_result(st, path, capacity), ch.length);
      mmlt_chain_step(&ch, pr, y, mmlt_target(&s, y, ch.length, importance), &ss, film, scale, mis);
      if (--left == 0) {
        mmlt_chain_flush(&ch, film, scale, mis);
        break;
      }
      int stride;
      pr = mmlt_proposal(&ch, large_step);
      mmlt_proposal_source(&ss, mmlt_chain_coords(coords, &ch, &stride), stride, &ch, pr, sigma);
      to = wf_mmlt_start(&s, st, shadows, path, capacity, &ch, &ss);
      if (to != SL_WF_TO_DONE) break;
      to = SL_WF_TO_NOWHERE;
    }
    SL_WF_SLOT(SL_WF_MMLT_LEFT).w = as_float(left);
    chains[c] = ch;
  }
  /* The next proposals join the paths the last shade queued in next (next[cur]); new
   * shadow rays go to the other shadow queue. */
  SL_WF_MMLT_PUSH(SL_WF_COUNT_NEXT(cur), SL_WF_COUNT_SHADOW(cur ^ 1u), path, to);
}

/* Closest hits of next[cur]'s camera and light paths. Work item 0 also resets the counters
 * of the queues this pass has read and will fill next (the step kernel before it has
 * read the step queue and this pass's shadow queue; the shade kernels after it fill them
 * and the other next-path queue). */
__kernel void wf_mmlt_extend(SL_SCENE_PARAMS, __global float4* st, __global const uint* queue,
                             volatile __global uint* counts, uint cur, uint capacity) {
  uint j = get_global_id(0);
  const uint n_camera = counts[SL_WF_COUNT_NEXT(cur)], n_light = counts[SL_WF_COUNT_NEXT(cur) + 1];
  if (j == 0) {
    counts[SL_WF_COUNT_DONE] = 0;
    counts[SL_WF_COUNT_SHADOW(cur)] = 0;
    counts[SL_WF_COUNT_NEXT(cur ^ 1u)] = counts[SL_WF_COUNT_NEXT(cur ^ 1u) + 1] = 0;
  }
  if (j >= n_camera + n_light) return;
  SL_SCENE_INIT(s);
  uint path = j < n_camera ? queue[j] : queue[capacity + (j - n_camera)];
  Hit h;
  intersect_closest(&s, SL_WF_SLOT(SL_WF_RAY_O).xyz, SL_WF_SLOT(SL_WF_RAY_D).xyz, SL_INF, &h);
  wf_store_hit(&SL_WF_SLOT(SL_WF_HIT), &h);
}

/* One vertex of camera path `path`: the loop body of camera_path_trace restricted to the
 * chain's length and strategy. Returns where the path goes next. */
inline int wf_mmlt_shade_camera_path(const SceneData* s, __global const MmltChain* chains, __global PssCoord* coords,
                                     __global float4* st, __global float4* shadows, uint path, uint capacity,
                                     float large_step, float sigma) {
  SampleSource ss;
  const PathSelect sel = wf_mmlt_selected(chains, coords, path, large_step, sigma, &ss);
  CameraPath p;
  wf_load_camera_path(st, path, capacity, &p);
  Hit h = wf_load_hit(&SL_WF_SLOT(SL_WF_HIT));
  SplitRadiance r;
  r.direct = r.indirect = (float3)(0.0f);
  bool scatters = false;
  SurfaceHit sh;
  float3 wo, wo_l;
  if (h.tri < 0) camera_path_escaped(s, &p, 1, sel, &r);
  else scatters = camera_path_arrive(s, &p, &h, &sh, &wo, &wo_l, 1, sel, &r);
  PathContribution pc = wf_mmlt_load_result(st, path, capacity);
  if (!is_black(r.direct) || !is_black(r.indirect))
    wf_mmlt_store_result(st, path, capacity, pc.c + (r.direct + r.indirect), pc.pixel);
  if (!scatters) return SL_WF_TO_DONE;
  camera_path_disperse(s, &ss, &p, &sh);
  ShadowQuery q;
  /* With the chain's strategy the path ends at its next-event estimate (camera_path_scatter
   * stops there): the estimate is the proposal's value, pending the shadow ray. */
  if (camera_path_nee(s, &ss, &p, &sh, wo, wo_l, 1, sel, &q)) {
    if (!is_valid_radiance(q.c)) return SL_WF_TO_DONE;
    q.pixel = pc.pixel;
    wf_store_shadow(shadows, path, capacity, &q);
    return SL_WF_TO_SHADOW;
  }
  if (!camera_path_scatter(s, &ss, &p, &h, &sh, wo, wo_l, 1, sel)) return SL_WF_TO_DONE;
  wf_store_camera_path(st, path, capacity, &p);
  return SL_WF_TO_CAMERA;
}

/* One vertex of light path `path`: the loop body of light_path_trace restricted to the
 * chain's length (the light strategy). */
inline int wf_mmlt_shade_light_path(const SceneData* s, __global const MmltChain* chains, __global PssCoord* coords,
                                    __global float4* st, __global float4* shadows, uint path, uint capacity,
                                    float large_step, float sigma) {
  Hit h = wf_load_hit(&SL_WF_SLOT(SL_WF_HIT));
  if (h.tri < 0) return SL_WF_TO_DONE;
  SampleSource ss;
  const PathSelect sel = wf_mmlt_selected(chains, coords, path, large_step, sigma, &ss);
  LightPath p;
  wf_load_light_path(st, path, capacity, &p);
  SurfaceHit sh;
  float3 wo, wo_l;
  if (!light_path_arrive(s, &p, &h, &sh, &wo, &wo_l, 1)) return SL_WF_TO_DONE;
  light_path_disperse(s, &ss, &p, &sh);
  ShadowQuery q;
  /* The connection of the chain's length ends the path (light_path_scatter stops there). */
  if (light_path_connect(s, &p, &sh, wo, wo_l, 1, sel, &q)) {
    if (!is_valid_radiance(q.c) || is_black(q.c)) return SL_WF_TO_DONE;
    wf_store_shadow(shadows, path, capacity, &q);
    return SL_WF_TO_SHADOW;
  }
  if (!light_path_scatter(s, &ss, &p, &h, &sh, wo, wo_l, 1, sel)) return SL_WF_TO_DONE;
  wf_store_light_path(st, path, capacity, &p);
  return SL_WF_TO_LIGHT;
}

/* next[cur]'s camera paths (KIND 0, the queue's first half) or light paths (KIND 1, its
 * second half); those that go on are queued in the other next-path queue. */
#define SL_WF_MMLT_SHADE_KERNEL(NAME, SHADE_PATH, KIND)                                                         \
  __kernel void NAME(SL_SCENE_PARAMS, __global const MmltChain* chains, __global PssCoord* coords,              \
                     __global float4* st, __global float4* shadows, __global const uint* queue, float large_step, \
                     float sigma, SL_WF_MMLT_QUEUES) {                                                          \
    __local uint group[SL_WF_GROUP_SLOTS];                                                                      \
    uint j = get_global_id(0);                                                                                  \
    const uint n = counts[SL_WF_COUNT_NEXT(cur) + (KIND)];                                                      \
    uint path = j < n ? queue[(KIND) * capacity + j] : 0;                                                       \
    int to = SL_WF_TO_NOWHERE;                                                                                  \
    if (j < n) {                                                                                                \
      SL_SCENE_INIT(s);                                                                                         \
      to = SHADE_PATH(&s, chains, coords, st, shadows, path, capacity, large_step, sigma);                      \
    }                                                                                                           \
    SL_WF_MMLT_PUSH(SL_WF_COUNT_NEXT(cur ^ 1u), SL_WF_COUNT_SHADOW(cur ^ 1u), path, to);                        \
  }

SL_WF_MMLT_SHADE_KERNEL(wf_mmlt_shade_camera, wf_mmlt_shade_camera_path, 0)
SL_WF_MMLT_SHADE_KERNEL(wf_mmlt_shade_light, wf_mmlt_shade_light_path, 1)
