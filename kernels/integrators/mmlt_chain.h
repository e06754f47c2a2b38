/* One Metropolis step of an MMLT chain, as a few functions of the chain's record: shared by
 * the megakernel (kernels/mmlt.cl, mmlt_mutate: a work item makes all of a chain's
 * mutations of a launch in one loop) and the wavefront (kernels/wavefront/mmlt.cl: the
 * proposal's path traced by stage kernels, the step taken by a kernel of its own). Both
 * take the same steps in the same order from the same numbers, so a chain is the same
 * chain in both.
 *
 * A step: the proposal's control numbers (mmlt_proposal: large step or small, keyed by
 * the proposal count), its path through the chain's coordinates (mmlt_proposal_source,
 * then integrators/mmlt_path.h), and mmlt_chain_step, which splats the proposal and the
 * current state by expected values (weights a and 1 - a; the current state's share is
 * kept pending until it changes: lazy splatting) and accepts or rejects. kernels/mmlt.cl's
 * opening comment has the weights and the normalisation. */
#ifndef SL_MMLT_CHAIN_H
#define SL_MMLT_CHAIN_H

#include "integrators/mmlt_path.h"

#ifndef SL_SOURCE_PSS
#error "a chain steps through its primary-sample-space coordinates: build with SL_SOURCE_PSS"
#endif

SL_PATH_STEP void mmlt_splat(__global float4* film, int pixel, float3 c, float weight) {
  float y = luminance(c);
  if (!(weight > 0.0f) || !(y > 0.0f) || pixel < 0) return;
  float3 v = c * (weight / y);
  if (is_valid_radiance(v)) splat_add(film, pixel, v);
}

/* Chain ch's first coordinate (stride per stream, ch->coord_step apart). */
SL_PATH_STEP __global PssCoord* mmlt_chain_coords(__global PssCoord* coords, const MmltChain* ch, int* stride) {
  *stride = sl_pss_stride(ch->length);
  return coords + ch->coord_offset;
}

/* Where chain c splats: the direct or indirect layer by its length; chains of odd index
 * into the odd_ buffers, the same as the others unless the driver wants two independent
 * half-images (their difference measures the image's variance: the selective method's
 * automatic time split). */
SL_PATH_STEP __global float4* mmlt_chain_film(const MmltChain* ch, int c, __global float4* splat_direct,
                                              __global float4* splat_indirect, __global float4* odd_splat_direct,
                                              __global float4* odd_splat_indirect) {
  const bool odd = (c & 1) != 0;
  return ch->length <= SL_DIRECT_MAX_LENGTH ? (odd ? odd_splat_direct : splat_direct)
                                            : (odd ? odd_splat_indirect : splat_indirect);
}

/* The mutations the chain makes in a launch of `mutations`: all of them, or for a chain
 * of a length with a share below one chain, the fraction `duty` (src/render/mmlt.cpp),
 * rounded at random so that the expectation is exact. */
SL_PATH_STEP uint mmlt_chain_mutations(const MmltChain* ch, uint mutations, float duty) {
  if (!(duty < 1.0f)) return mutations;
  float u = sl_hash_uniform(pss_proposal_key(ch->key, ch->large_proposed + ch->small_proposed), SL_PSS_CONTROL, 2);
  return (uint)floor((float)mutations * duty + u);
}

/* The chain's next proposal: its iteration (the clock of the lazy coordinates), its number
 * (which keys its numbers) and whether it is a large step. A function of the record
 * alone, which does not change until the step is taken: every stage of the wavefront
 * recomputes it. */
typedef struct {
  uint iteration, number, key;
  int large;
} MmltProposal;

SL_PATH_STEP MmltProposal mmlt_proposal(const MmltChain* ch, float large_step) {
  MmltProposal pr;
  pr.iteration = ch->iteration + 1;
  pr.number = ch->large_proposed + ch->small_proposed + 1;
  pr.key = pss_proposal_key(ch->key, pr.number);
  pr.large = sl_hash_uniform(pr.key, SL_PSS_CONTROL, 0) < large_step;
  return pr;
}

/* The sample source of proposal pr: chain ch's coordinates x, mutated lazily as read. */
SL_PATH_STEP void mmlt_proposal_source(SampleSource* ss, __global PssCoord* x, int stride, const MmltChain* ch,
                                       MmltProposal pr, float sigma) {
  pss_source_init(ss, x, stride, ch->coord_step, ch->key, pr.iteration, pr.number, ch->last_large,
                  ch->last_large_proposal, pr.large, sigma);
}

/* The splat weight of the current state per unit of its pending weight (1 - a). */
SL_PATH_STEP float mmlt_current_weight(float fx, float scale, float mis) {
  return mis > 0.0f && fx > 0.0f ? scale * fx / (fx + mis) : scale;
}

/* Proposal pr, whose path (sample source ss) made y with target fy: splatted with weight
 * a = min(1, fy / fx), the current state's pending weight raised by 1 - a, and the
 * proposal accepted with probability a (the current state splatted then) or rejected
 * (every coordinate it touched restored). scale = length_scale of the chain's length,
 * mis = its length_mis (0: plain MMLT). */
SL_PATH_STEP void mmlt_chain_step(MmltChain* ch, MmltProposal pr, PathContribution y, float fy, SampleSource* ss,
                                  __global float4* film, float scale, float mis) {
  const float fx = ch->current.w;
  float a = fx > 0.0f ? fmin(1.0f, fy / fx) : 1.0f;
  if (fy > 0.0f) {
    float w = mis > 0.0f ? scale * fy / (fy + mis) : scale;
    mmlt_splat(film, y.pixel, y.c, (pr.large && mis > 0.0f ? a + 1.0f : a) * w);
  }
  ch->pending += 1.0f - a;
  if (pr.large) {
    ++ch->large_proposed;
    ch->large_sum += fy;
    ch->large_sum2 += fy * fy;
  } else {
    ++ch->small_proposed;
  }
  if (sl_hash_uniform(pr.key, SL_PSS_CONTROL, 1) < a) {
    mmlt_splat(film, ch->pixel, f4to3(ch->current), ch->pending * mmlt_current_weight(fx, scale, mis));
    ch->pending = 0.0f;
    ch->current = (float4)(y.c, fy);
    ch->pixel = y.pixel;
    if (pr.large) {
      ch->last_large = pr.iteration;
      ch->last_large_proposal = pr.number;
      ++ch->large_accepted;
    } else {
      ++ch->small_accepted;
    }
    ch->rejection_run = 0;
    ch->iteration = pr.iteration;
  } else {
    pss_restore(ss);
    ch->max_rejection_run = max(ch->max_rejection_run, ++ch->rejection_run);
  }
}

/* The current state's pending weight splatted (at the end of a launch). */
SL_PATH_STEP void mmlt_chain_flush(MmltChain* ch, __global float4* film, float scale, float mis) {
  mmlt_splat(film, ch->pixel, f4to3(ch->current), ch->pending * mmlt_current_weight(ch->current.w, scale, mis));
  ch->pending = 0.0f;
}

#endif
