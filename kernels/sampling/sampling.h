/* Warps from the unit square, and the sample-source calls every path decision uses. */
#ifndef SL_SAMPLING_H
#define SL_SAMPLING_H

/* The program is built with exactly one sample source (SL_SOURCE_*), chosen at build time
 * because OpenCL C has no function pointers; all of them provide SampleSource and
 * sample_1d(source, stream, dim). */
#if defined(SL_SOURCE_ARRAY)
#include "sampling/source_array.h"
#elif defined(SL_SOURCE_PSS)
#include "sampling/source_pss.h"
#elif defined(SL_SOURCE_SOBOL)
#include "sampling/source_sobol.h"
#else
#include "sampling/source_hash.h"
#endif

#ifndef SL_SOURCE_HAS_SAMPLE_2D
inline float2 sample_2d(SampleSource* s, int stream, int dim) {
  return (float2)(sample_1d(s, stream, dim), sample_1d(s, stream, dim + 1));
}
#endif

/* (cos x, sin x) for |x| <= pi/4 by their Taylor polynomials (error below 3e-8, under a
 * float's rounding): OpenCL's cos and sin reduce their argument on every call, 4.8 % of
 * IBPT's time on the Cornell box under PoCL (bench/RESULTS.md, "Where the time goes"). */
inline float2 cos_sin_quarter(float x) {
  float x2 = x * x;
  float c = 1.0f + x2 * (-1.0f / 2 + x2 * (1.0f / 24 + x2 * (-1.0f / 720 + x2 * (1.0f / 40320))));
  float s = x * (1.0f + x2 * (-1.0f / 6 + x2 * (1.0f / 120 + x2 * (-1.0f / 5040 + x2 * (1.0f / 362880)))));
  return (float2)(c, s);
}

inline float2 concentric_disk(float2 u) {
  float2 o = 2.0f * u - (float2)(1.0f, 1.0f);
  if (o.x == 0.0f && o.y == 0.0f) return (float2)(0.0f, 0.0f);
  /* theta = pi/4 (o.y / o.x), or pi/2 - pi/4 (o.x / o.y): (cos, sin) of the latter is
   * (sin, cos) of pi/4 (o.x / o.y). */
  if (fabs(o.x) > fabs(o.y)) return o.x * cos_sin_quarter((SL_PI / 4.0f) * (o.y / o.x));
  float2 cs = cos_sin_quarter((SL_PI / 4.0f) * (o.x / o.y));
  return o.y * (float2)(cs.y, cs.x);
}

/* Cosine-weighted direction around +z; pdf = cos / pi. */
inline float3 cosine_hemisphere(float2 u) {
  float2 d = concentric_disk(u);
  float z = sqrt(fmax(0.0f, 1.0f - d.x * d.x - d.y * d.y));
  return (float3)(d.x, d.y, z);
}

/* Uniform direction on the sphere; pdf = 1 / (4 pi). */
inline float3 uniform_sphere(float2 u) {
  float z = 1.0f - 2.0f * u.x;
  float r = sqrt(fmax(0.0f, 1.0f - z * z));
  float phi = 2.0f * SL_PI * u.y;
  return (float3)(r * cos(phi), r * sin(phi), z);
}

/* Uniform barycentrics (b1, b2) on a triangle (square-root parameterisation). */
inline float2 uniform_triangle(float2 u) {
  float su = sqrt(u.x);
  return (float2)(1.0f - su, u.y * su);
}

#endif
