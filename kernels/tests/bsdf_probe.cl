/* Probes of bsdf.h for tests/unit/test_bsdf.cpp: the BSDF exactly as the device runs it.
 *
 * A material arrives as a flat float array (no host mirror of BsdfParams):
 *   [0..2] base  [3..5] spec_f0  [6] spec_weight  [7] metallic  [8] alpha  [9] ior
 *   [10] transmission  [11] clearcoat  [12] cc_alpha  [13] thin (0 or 1)  [14] alpha_y
 *   [15..17] sheen  [18] sheen_alpha
 * Directions are 3 floats each, random numbers 3 floats per sample (u_lobe, u_dir.x, u_dir.y). */
#include "common/prelude.h"

#define SL_PROBE_SAMPLE_STRIDE 12
#define SL_PROBE_EVAL_STRIDE 4

inline BsdfParams probe_params(__global const float* p) {
  BsdfParams b;
  b.base = (float3)(p[0], p[1], p[2]);
  b.spec_f0 = (float3)(p[3], p[4], p[5]);
  b.spec_weight = p[6];
  b.metallic = p[7];
  b.alpha = p[8];
  b.ior = p[9];
  b.transmission = p[10];
  b.clearcoat = p[11];
  b.cc_alpha = p[12];
  b.thin = p[13] != 0.0f;
#if SL_BSDF_EXTENDED
  b.alpha_y = p[14];
  b.sheen = (float3)(p[15], p[16], p[17]);
  b.sheen_alpha = p[18];
#endif
  return b;
}

/* One bsdf_sample per work item for a fixed wo. out, 12 floats per sample:
 *   [0..2] wi  [3..5] weight  [6] pdf  [7] delta  [8] lobe  [9] ok (1 or 0)  [10..11] 0
 * On failure everything but ok is 0. */
__kernel void bsdf_probe_sample(__global const float* params, float4 wo4, int radiance, __global const float* u,
                                __global float* out, int n) {
  int i = get_global_id(0);
  if (i >= n) return;
  BsdfParams b = probe_params(params);
  float3 wo = (float3)(wo4.x, wo4.y, wo4.z);
  BsdfSample s;
  bool ok = bsdf_sample(&b, wo, u[3 * i], (float2)(u[3 * i + 1], u[3 * i + 2]), radiance, &s);
  __global float* o = out + SL_PROBE_SAMPLE_STRIDE * i;
  for (int k = 0; k < SL_PROBE_SAMPLE_STRIDE; ++k) o[k] = 0.0f;
  if (!ok) return;
  o[0] = s.wi.x;
  o[1] = s.wi.y;
  o[2] = s.wi.z;
  o[3] = s.weight.x;
  o[4] = s.weight.y;
  o[5] = s.weight.z;
  o[6] = s.pdf;
  o[7] = (float)s.delta;
  o[8] = (float)s.lobe;
  o[9] = 1.0f;
}

/* bsdf_eval per work item. wo[wo_stride * i ..] (wo_stride 0: one wo for all), wi[3 i ..].
 * out, 4 floats per item: [0..2] f  [3] bsdf_pdf. */
__kernel void bsdf_probe_eval(__global const float* params, __global const float* wo, int wo_stride,
                              __global const float* wi, int radiance, __global float* out, int n) {
  int i = get_global_id(0);
  if (i >= n) return;
  BsdfParams b = probe_params(params);
  float3 o = (float3)(wo[wo_stride * i], wo[wo_stride * i + 1], wo[wo_stride * i + 2]);
  float3 d = (float3)(wi[3 * i], wi[3 * i + 1], wi[3 * i + 2]);
  float pdf_eval;
  float3 f = bsdf_eval(&b, o, d, radiance, &pdf_eval);
  __global float* r = out + SL_PROBE_EVAL_STRIDE * i;
  r[0] = f.x;
  r[1] = f.y;
  r[2] = f.z;
  r[3] = bsdf_pdf(&b, o, d);
}

#ifdef SL_FEATURE_SHEEN
/* The sheen albedo table's lookup (bsdf/sheen.h) at cos[i] for sheen alpha a. */
__kernel void bsdf_probe_sheen_albedo(__global const float* cos_o, float a, __global float* out, int n) {
  int i = get_global_id(0);
  if (i < n) out[i] = sheen_albedo(cos_o[i], a);
}
#endif
