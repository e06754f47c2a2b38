/* Owen-scrambled Sobol points, one 2D (or 1D) pattern per decision, declared once for C++
 * and OpenCL C (the host's tests check the kernels' numbers and the points' strata).
 *
 * Each decision of a path (stream, dimension pair) gets the first two Sobol dimensions,
 * a (0,2)-sequence, over the pixel's sample index, with its own hash-seeded index shuffle
 * and coordinate scrambles: "padded" Sobol as in pbrt-v4's PaddedSobolSampler, with the
 * hash-based nested uniform scramble of Burley, "Practical Hash-based Owen Scrambling"
 * (JCGT 2020). Why it stays unbiased and stratified:
 *  - the scramble flips each bit of x from a hash of the bits above it, so it permutes
 *    every aligned block of 2^m values within itself (a nested uniform scramble);
 *  - so the first 2^m shuffled indices of a pixel are one aligned block of the Sobol
 *    sequence, a (0,m,2)-net, and scrambled coordinates keep the net: every 2D sample of
 *    every decision is stratified in all elementary intervals at each power of two;
 *  - each point is uniform on [0,1)^2 (Owen scrambling), so every estimate stays unbiased;
 *  - decisions use independent seeds, so no two dimensions are correlated. */
#ifndef SELMLT_SOBOL_H
#define SELMLT_SOBOL_H

#include "selmlt/device_types.h"

/* Decisions of path vertices from this one on draw the hash source's numbers instead: the
 * stratification pays on the first bounces (the pixel, the first directions, the first
 * light samples) and each Sobol number costs several hashes (bench/RESULTS.md, "Sobol
 * points"). */
#define SL_SOBOL_VERTICES 2

SL_INLINE sl_uint sl_reverse_bits(sl_uint x) {
  x = ((x >> 1) & 0x55555555U) | ((x & 0x55555555U) << 1);
  x = ((x >> 2) & 0x33333333U) | ((x & 0x33333333U) << 2);
  x = ((x >> 4) & 0x0f0f0f0fU) | ((x & 0x0f0f0f0fU) << 4);
  x = ((x >> 8) & 0x00ff00ffU) | ((x & 0x00ff00ffU) << 8);
  return (x >> 16) | (x << 16);
}

/* Burley's Laine-Karras-style hash on reversed bits: a bit of the result depends only on
 * the bits below it (adds and multiplies carry upwards). */
SL_INLINE sl_uint sl_laine_karras(sl_uint x, sl_uint seed) {
  x += seed;
  x ^= x * 0x6c50b47cU;
  x ^= x * 0xb82f1e52U;
  x ^= x * 0xc7afe638U;
  x ^= x * 0x8d22f6e6U;
  return x;
}

/* Nested uniform scramble of the bits of x, most significant first: in reversed order the
 * hash's bits depend on the bits below them, which are the bits above them in x's order. */
SL_INLINE sl_uint sl_owen_scramble(sl_uint x, sl_uint seed) {
  return sl_reverse_bits(sl_laine_karras(sl_reverse_bits(x), seed));
}

/* Sobol dimension 1 (direction numbers v_k = v_{k-1} ^ v_{k-1} >> 1, the rows of Pascal's
 * triangle mod 2) of index i, in reversed bit order: bit j of the fraction (from the top)
 * is the xor of the index bits k with C(k, j) odd, that is (Lucas) with j a bit-subset of
 * k: a sum over supersets, five shift-and-xor steps. Dimension 0 (van der Corput) of i in
 * reversed order is i itself. */
SL_INLINE sl_uint sl_sobol_1_reversed(sl_uint i) {
  i ^= (i >> 1) & 0x55555555U;
  i ^= (i >> 2) & 0x33333333U;
  i ^= (i >> 4) & 0x0f0f0f0fU;
  i ^= (i >> 8) & 0x00ff00ffU;
  i ^= (i >> 16) & 0x0000ffffU;
  return i;
}

/* The seed of the 2D pattern of (stream, pair) for the path key `key` (seed and pixel, or
 * light path; not the sample), and the scrambled index of sample `index` in it. */
SL_INLINE sl_uint sl_sobol_seed(sl_uint key, sl_int stream, sl_int pair) {
  return sl_hash_u32(key ^ sl_hash_u32(((sl_uint)stream << 24) ^ (sl_uint)pair ^ 0x2c1b3c6dU));
}

/* Coordinate `coord` (0 or 1) of the pattern's point of scrambled index `shuffled`, Owen
 * scrambled (the reversals of sobol and of the scramble cancel). 24 bits, as
 * sl_hash_uniform, so the float is exact and below 1. */
SL_INLINE float sl_sobol_coordinate(sl_uint shuffled, sl_uint seed, sl_int coord) {
  sl_uint rev = coord == 0 ? shuffled : sl_sobol_1_reversed(shuffled);
  sl_uint x = sl_reverse_bits(sl_laine_karras(rev, sl_hash_u32(seed ^ (0x68bc21ebU + (sl_uint)coord))));
  return (float)(x >> 8) * (1.0f / 16777216.0f);
}

/* Coordinate `coord` of sample `index` of the 2D pattern of (stream, pair). */
SL_INLINE float sl_sobol_uniform(sl_uint key, sl_uint index, sl_int stream, sl_int pair, sl_int coord) {
  sl_uint seed = sl_sobol_seed(key, stream, pair);
  return sl_sobol_coordinate(sl_owen_scramble(index, seed), seed, coord);
}

#endif
