/* Isotropic Trowbridge-Reitz (GGX) microfacets, in the local frame (z = normal), with
 * Heitz's visible-normal sampling and the height-correlated Smith masking. */
#ifndef SL_MICROFACET_H
#define SL_MICROFACET_H

/* SL_DELTA_ALPHA (selmlt/device_types.h): below it a lobe is a delta lobe. */

inline float ggx_d(float3 h, float alpha) {
  float a2 = alpha * alpha;
  float c2 = h.z * h.z;
  float d = c2 * (a2 - 1.0f) + 1.0f;
  return a2 / (SL_PI * d * d);
}

inline float ggx_lambda(float3 w, float alpha) {
  float c2 = w.z * w.z;
  float s2 = fmax(0.0f, 1.0f - c2);
  if (c2 <= 0.0f) return SL_INF;
  float tan2 = s2 / c2;
  return 0.5f * (-1.0f + sqrt(1.0f + alpha * alpha * tan2));
}

inline float ggx_g1(float3 w, float alpha) { return 1.0f / (1.0f + ggx_lambda(w, alpha)); }
inline float ggx_g(float3 wo, float3 wi, float alpha) {
  return 1.0f / (1.0f + ggx_lambda(wo, alpha) + ggx_lambda(wi, alpha));
}

/* Density of visible normals h seen from w (w may be below the surface). */
inline float ggx_pdf_visible(float3 w, float3 h, float alpha) {
  float cz = fabs(w.z);
  if (cz == 0.0f) return 0.0f;
  return ggx_g1(w, alpha) / cz * ggx_d(h, alpha) * fabs(dot(w, h));
}

/* Samples a visible normal (upper hemisphere) for direction w. */
inline float3 ggx_sample_visible(float3 w, float alpha, float2 u) {
  float3 wh = normalize((float3)(alpha * w.x, alpha * w.y, w.z));
  if (wh.z < 0.0f) wh = -wh;
  float lensq = wh.x * wh.x + wh.y * wh.y;
  float3 t1 = lensq > 1e-12f ? (float3)(-wh.y, wh.x, 0.0f) * rsqrt(lensq) : (float3)(1.0f, 0.0f, 0.0f);
  float3 t2 = cross(wh, t1);
  float r = sqrt(u.x);
  float phi = 2.0f * SL_PI * u.y;
  float p1 = r * cos(phi), p2 = r * sin(phi);
  float s = 0.5f * (1.0f + wh.z);
  p2 = (1.0f - s) * sqrt(fmax(0.0f, 1.0f - p1 * p1)) + s * p2;
  float3 nh = p1 * t1 + p2 * t2 + sqrt(fmax(0.0f, 1.0f - p1 * p1 - p2 * p2)) * wh;
  return normalize((float3)(alpha * nh.x, alpha * nh.y, fmax(1e-6f, nh.z)));
}

#endif
