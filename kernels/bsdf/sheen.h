/* KHR_materials_sheen: the Charlie sheen of Estevez and Kulla (2017, "Production Friendly
 * Microfacet Sheen BRDF"), with the distribution, the fitted visibility and the albedo
 * scaling of the layers below as the Khronos glTF sample viewer defines them:
 *   f_sheen = colour D(h) V(wo, wi),  D = (2 + 1/a) sin(theta_h)^(1/a) / (2 pi),  a = r^2,
 *   V = clamp(1 / ((1 + L(cos_o) + L(cos_i)) 4 cos_o cos_i), 0, 1)  (L: their lambda fit),
 * and the lobes under the sheen scaled by min(1 - max(colour) E(cos_o), 1 - max(colour)
 * E(cos_i)), E the sheen's directional albedo (a table, sheen_albedo.h). Roughness below
 * SL_SHEEN_MIN_ROUGHNESS is rendered at it (the lobe's ring at grazing angles gets too thin
 * for float). The lobe is sampled by the cosine, bsdf.h's lobe SL_LOBE_SHEEN. */
#ifndef SL_SHEEN_H
#define SL_SHEEN_H

#include "bsdf/sheen_albedo.h"

#define SL_SHEEN_MIN_ROUGHNESS 0.07f

inline float sheen_d(float cos_h, float a) {
  float inv = 1.0f / a;
  float sin2 = fmax(0.0f, 1.0f - cos_h * cos_h);
  return (2.0f + inv) * pow(sin2, 0.5f * inv) * (0.5f * SL_INV_PI);
}

/* Estevez and Kulla's fit of log lambda, blended between a = 0 and a = 1 by (1 - a)^2. */
inline float sheen_log_lambda(float x, float a) {
  float t = sqr(1.0f - a);
  float fa = mix(21.5473f, 25.3245f, t), fb = mix(3.82987f, 3.32435f, t), fc = mix(0.19823f, 0.16801f, t);
  float fd = mix(-1.97760f, -1.27393f, t), fe = mix(-4.32054f, -4.85967f, t);
  return fa / (1.0f + fb * pow(x, fc)) + fd * x + fe;
}

inline float sheen_lambda(float c, float a) {
  return c < 0.5f ? exp(sheen_log_lambda(c, a)) : exp(2.0f * sheen_log_lambda(0.5f, a) - sheen_log_lambda(fmax(0.0f, 1.0f - c), a));
}

inline float sheen_v(float co, float ci, float a) {
  float den = (1.0f + sheen_lambda(co, a) + sheen_lambda(ci, a)) * 4.0f * co * ci;
  return den > 0.0f ? clamp(1.0f / den, 0.0f, 1.0f) : 1.0f;
}

/* D V for wo, wi in the upper hemisphere (times the colour by the caller). */
inline float sheen_brdf(float3 wo, float3 wi, float a) {
  float3 h = wo + wi;
  float hl = length(h);
  if (!(hl > 0.0f)) return 0.0f;
  return sheen_d(h.z / hl, a) * sheen_v(wo.z, wi.z, a);
}

/* E(cos): bilinear in the table of sheen_albedo.h over cos and roughness sqrt(a). */
inline float sheen_albedo(float c, float a) {
  float x = clamp(c, 0.0f, 1.0f) * (SL_SHEEN_TABLE_N - 1), y = clamp(sqrt(a), 0.0f, 1.0f) * (SL_SHEEN_TABLE_N - 1);
  int x0 = min((int)x, SL_SHEEN_TABLE_N - 2), y0 = min((int)y, SL_SHEEN_TABLE_N - 2);
  float fx = x - (float)x0, fy = y - (float)y0;
  float e00 = sl_sheen_albedo[y0 * SL_SHEEN_TABLE_N + x0], e01 = sl_sheen_albedo[y0 * SL_SHEEN_TABLE_N + x0 + 1];
  float e10 = sl_sheen_albedo[(y0 + 1) * SL_SHEEN_TABLE_N + x0], e11 = sl_sheen_albedo[(y0 + 1) * SL_SHEEN_TABLE_N + x0 + 1];
  return mix(mix(e00, e01, fx), mix(e10, e11, fx), fy);
}

#endif
