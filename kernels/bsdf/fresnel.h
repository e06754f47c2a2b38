/* Fresnel terms: Schlick for the glTF specular and metal lobes, exact for dielectrics. */
#ifndef SL_FRESNEL_H
#define SL_FRESNEL_H

inline float schlick_weight(float c) {
  float m = clamp(1.0f - c, 0.0f, 1.0f);
  float m2 = m * m;
  return m2 * m2 * m;
}
inline float3 fresnel_schlick3(float3 f0, float c) { return f0 + ((float3)(1.0f) - f0) * schlick_weight(c); }
inline float fresnel_schlick(float f0, float c) { return f0 + (1.0f - f0) * schlick_weight(c); }

/* Unpolarised Fresnel reflectance of a dielectric interface; cos_i < 0 means the ray
 * comes from the inside (relative ior eta = n_inside / n_outside). */
inline float fresnel_dielectric(float cos_i, float eta) {
  cos_i = clamp(cos_i, -1.0f, 1.0f);
  if (cos_i < 0.0f) {
    eta = 1.0f / eta;
    cos_i = -cos_i;
  }
  float sin2_t = (1.0f - cos_i * cos_i) / (eta * eta);
  if (sin2_t >= 1.0f) return 1.0f;
  float cos_t = sqrt(fmax(0.0f, 1.0f - sin2_t));
  float r_par = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
  float r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
  return 0.5f * (r_par * r_par + r_perp * r_perp);
}

/* Refracts w (pointing away from the surface) through normal n (same side as the
 * outside) for relative ior eta; false on total internal reflection. *etap receives the
 * relative ior across the interface in the direction of travel. */
inline bool refract_dir(float3 w, float3 n, float eta, float* etap, float3* wt) {
  float cos_i = dot(n, w);
  if (cos_i < 0.0f) {
    eta = 1.0f / eta;
    cos_i = -cos_i;
    n = -n;
  }
  float sin2_t = fmax(0.0f, 1.0f - cos_i * cos_i) / (eta * eta);
  if (sin2_t >= 1.0f) return false;
  float cos_t = sqrt(1.0f - sin2_t);
  *wt = -w / eta + (cos_i / eta - cos_t) * n;
  *etap = eta;
  return true;
}

inline float3 reflect_dir(float3 w, float3 n) { return -w + 2.0f * dot(w, n) * n; }

#endif
