/* Multiplexed Metropolis light transport: a population of Markov chains in primary
 * sample space, one per work item (src/render/mmlt.cpp drives them).
 *
 * One file, built three ways, because the sample source is chosen at build time:
 *  - SL_SOURCE_HASH: mmlt_bootstrap, independent paths of every length that estimate the
 *    normalisation b per length and from which the host picks the chains' start states;
 *  - SL_SOURCE_PSS: mmlt_start (replays a chain's bootstrap path from its stored hash
 *    numbers) and mmlt_mutate (large and small steps, expected-value splatting);
 *  - SL_SOURCE_ARRAY: mmlt_replay, a chain's coordinates read back and fed through the
 *    plain array source (tests: the PSS vector reconstructs the chain's path).
 *
 * The target function is f(x) = luminance(c(x)) * alpha(pixel(x)), alpha the per-pixel
 * importance. Each mutation splats the proposal y with weight a = min(1, f(y)/f(x)) and
 * the current state x with 1 - a, both as c / luminance(c) times length_scale[n] =
 * b_n / (chains of length n): then the film, multiplied by pixels / (mutations per
 * chain), estimates alpha * I (eq. 3 of METHOD.md, not divided by alpha again). The
 * current state's weight accumulates while it stays current and is splatted once, when
 * it changes or at the end of a launch (lazy splatting).
 *
 * Kelemen et al.'s combination (--method mis): the large steps are independent uniform
 * samples of primary sample space, an ordinary Monte Carlo estimator of their own, and
 * are combined with the chain's samples (density f / b_n) by the balance heuristic.
 * With p_L the large-step probability, every sample's weight b_n gets the factor
 * f / (f + p_L b_n), and a large step's proposal is splatted once more as an independent
 * sample (weight 1 instead of a). Per mutation the expectation is then
 * integral of c (f / b_n + p_L) / (f / b_n + p_L): unbiased, and where f is small against
 * p_L b_n (dim paths the chains visit rarely) the independent samples carry the image.
 * length_mis[n] = p_L b_n, or 0 for plain MMLT (the factor is then 1). */
#include "common/prelude.h"
#include "integrators/mmlt_path.h"

/* The sample index of bootstrap path keys (sl_path_key(seed, bootstrap index, this)). */
#define SL_MMLT_BOOTSTRAP_SAMPLE 0xb0075eedu

#if defined(SL_SOURCE_HASH)
/* Bootstrap path `first + i` has length min_length + (index mod num_lengths); out[i] is
 * its target. */
__kernel void mmlt_bootstrap(SL_SCENE_PARAMS, __global const float* importance, __global float* out, int min_length,
                             int num_lengths, uint seed, uint first, uint count) {
  uint i = get_global_id(0);
  SL_SCENE_INIT(s);
  if (i >= count) return;
  uint index = first + i;
  int length = min_length + (int)(index % (uint)num_lengths);
  SampleSource ss;
  sample_source_init(&ss, seed, index, SL_MMLT_BOOTSTRAP_SAMPLE);
  PathContribution pc = mmlt_path_contribution(&s, &ss, length);
  out[i] = mmlt_target(&s, pc, length, importance);
}
#endif

#if defined(SL_SOURCE_PSS)
#include "integrators/mmlt_chain.h"

/* Fills each chain's coordinates with its bootstrap path's numbers and evaluates that
 * path as the chain's current state. */
__kernel void mmlt_start(SL_SCENE_PARAMS, __global MmltChain* chains, __global PssCoord* coords,
                         __global const float* importance, uint seed, int num_chains) {
  int c = get_global_id(0);
  SL_SCENE_INIT(s);
  if (c >= num_chains) return;
  MmltChain ch = chains[c];
  int stride;
  __global PssCoord* x = mmlt_chain_coords(coords, &ch, &stride);
  uint key = sl_path_key(seed, ch.bootstrap_index, SL_MMLT_BOOTSTRAP_SAMPLE);
  for (int stream = 0; stream < SL_NUM_STREAMS; ++stream)
    for (int dim = 0; dim < stride; ++dim) {
      PssCoord pc;
      pc.value = pc.backup = sl_hash_uniform(key, stream, dim);
      pc.last_mod = pc.backup_mod = 0;
      x[(stream * stride + dim) * ch.coord_step] = pc;
    }
  SampleSource ss;
  pss_source_init(&ss, x, stride, ch.coord_step, ch.key, 0, 0, 0, 0, 0, 0.0f);
  PathContribution pc = mmlt_path_contribution(&s, &ss, ch.length);
  ch.current = (float4)(pc.c, mmlt_target(&s, pc, ch.length, importance));
  ch.pixel = pc.pixel;
  ch.iteration = ch.last_large = ch.last_large_proposal = 0;
  ch.pending = 0.0f;
  ch.large_proposed = ch.large_accepted = ch.small_proposed = ch.small_accepted = 0;
  ch.large_sum = ch.large_sum2 = 0.0f;
  ch.rejection_run = ch.max_rejection_run = 0;
  chains[c] = ch;
}

/* `mutations` Metropolis steps of every chain (integrators/mmlt_chain.h): a large step
 * (every coordinate redrawn) with probability large_step, else a small step
 * (sampling/source_pss.h, largest step sigma). */
__kernel void mmlt_mutate(SL_SCENE_PARAMS, __global MmltChain* chains, __global PssCoord* coords,
                          __global const float* importance, __global const float* length_scale,
                          __global const float* length_duty, __global const float* length_mis, __global float4* splat_direct,
                          __global float4* splat_indirect, __global float4* odd_splat_direct,
                          __global float4* odd_splat_indirect, int num_chains, uint mutations, float large_step,
                          float sigma) {
  int c = get_global_id(0);
  SL_SCENE_INIT(s);
  if (c >= num_chains) return;
  MmltChain ch = chains[c];
  int stride;
  __global PssCoord* x = mmlt_chain_coords(coords, &ch, &stride);
  __global float4* film = mmlt_chain_film(&ch, c, splat_direct, splat_indirect, odd_splat_direct, odd_splat_indirect);
  const float scale = length_scale[ch.length];
  const float mis = length_mis[ch.length];
  const uint todo = mmlt_chain_mutations(&ch, mutations, length_duty[ch.length]);
  for (uint j = 0; j < todo; ++j) {
    MmltProposal pr = mmlt_proposal(&ch, large_step);
    SampleSource ss;
    mmlt_proposal_source(&ss, x, stride, &ch, pr, sigma);
    PathContribution y = mmlt_path_contribution(&s, &ss, ch.length);
    mmlt_chain_step(&ch, pr, y, mmlt_target(&s, y, ch.length, importance), &ss, film, scale, mis);
  }
  mmlt_chain_flush(&ch, film, scale, mis);
  chains[c] = ch;
}
#endif

#if defined(SL_SOURCE_ARRAY)
/* The path that chain c's coordinate values make, fed through the plain array source:
 * u holds the values where the coordinates are (PssCoord.value, nothing else);
 * out[c] = (contribution, pixel). */
__kernel void mmlt_replay(SL_SCENE_PARAMS, __global const float* u, __global const MmltChain* chains, int num_chains,
                          __global float4* out) {
  int c = get_global_id(0);
  SL_SCENE_INIT(s);
  if (c >= num_chains) return;
  SampleSource ss;
  ss.u = u + chains[c].coord_offset;
  ss.stride = sl_pss_stride(chains[c].length);
  ss.step = chains[c].coord_step;
  PathContribution pc = mmlt_path_contribution(&s, &ss, chains[c].length);
  out[c] = (float4)(pc.c, (float)pc.pixel);
}
#endif
