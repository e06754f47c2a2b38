/* Trowbridge-Reitz (GGX) microfacets, in the local frame (z = normal, x = the frame's
 * tangent), with Heitz's visible-normal sampling and the height-correlated Smith masking.
 * a = (alpha along x, alpha along y). Programs built with SL_FEATURE_ANISOTROPY use the
 * anisotropic forms (Heitz 2014, "Understanding the masking-shadowing function", eqs. 85
 * and 86); the others read a.x only, in the isotropic forms they reduce to, so that
 * scenes without anisotropy run the code (and get the images) they had before. */
#ifndef SL_MICROFACET_H
#define SL_MICROFACET_H

/* SL_DELTA_ALPHA (selmlt/device_types.h): below it a lobe is a delta lobe. */

inline float ggx_d(float3 h, float2 a) {
#ifdef SL_FEATURE_ANISOTROPY
  /* 1 / (pi ax ay (hx^2/ax^2 + hy^2/ay^2 + hz^2)^2) */
  float3 s = (float3)(h.x / a.x, h.y / a.y, h.z);
  float d = dot(s, s);
  return 1.0f / (SL_PI * a.x * a.y * d * d);
#else
  float a2 = a.x * a.x;
  float c2 = h.z * h.z;
  float d = c2 * (a2 - 1.0f) + 1.0f;
  return a2 / (SL_PI * d * d);
#endif
}

inline float ggx_lambda(float3 w, float2 a) {
  float c2 = w.z * w.z;
  if (c2 <= 0.0f) return SL_INF;
#ifdef SL_FEATURE_ANISOTROPY
  /* alpha^2 tan^2 with the alpha of w's azimuth: (ax^2 wx^2 + ay^2 wy^2) / wz^2 */
  float at2 = (sqr(a.x * w.x) + sqr(a.y * w.y)) / c2;
#else
  float s2 = fmax(0.0f, 1.0f - c2);
  float at2 = a.x * a.x * (s2 / c2);
#endif
  return 0.5f * (-1.0f + sqrt(1.0f + at2));
}

inline float ggx_g1(float3 w, float2 a) { return 1.0f / (1.0f + ggx_lambda(w, a)); }
inline float ggx_g(float3 wo, float3 wi, float2 a) {
  return 1.0f / (1.0f + ggx_lambda(wo, a) + ggx_lambda(wi, a));
}

/* Density of visible normals h seen from w (w may be below the surface). */
inline float ggx_pdf_visible(float3 w, float3 h, float2 a) {
  float cz = fabs(w.z);
  if (cz == 0.0f) return 0.0f;
  return ggx_g1(w, a) / cz * ggx_d(h, a) * fabs(dot(w, h));
}

/* Samples a visible normal (upper hemisphere) for direction w: stretch w to the
 * configuration of unit roughness, sample the projected hemisphere there, unstretch. */
inline float3 ggx_sample_visible(float3 w, float2 a, float2 u) {
#ifndef SL_FEATURE_ANISOTROPY
  a.y = a.x;
#endif
  float3 wh = normalize((float3)(a.x * w.x, a.y * w.y, w.z));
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
  return normalize((float3)(a.x * nh.x, a.y * nh.y, fmax(1e-6f, nh.z)));
}

#endif
