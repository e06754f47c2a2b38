/* Small vector helpers shared by every kernel. */
#ifndef SL_MATH_H
#define SL_MATH_H

#define SL_PI 3.14159265358979323846f
#define SL_INV_PI 0.31830988618379067154f
#define SL_INV_4PI 0.07957747154594767f
#define SL_INF 1e30f

inline float3 f4to3(float4 v) { return (float3)(v.x, v.y, v.z); }
inline float3 farr3(const __global float* v) { return (float3)(v[0], v[1], v[2]); }
inline float sqr(float x) { return x * x; }
inline float luminance(float3 c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }
inline float max3(float3 c) { return fmax(c.x, fmax(c.y, c.z)); }
inline bool is_black(float3 c) { return c.x <= 0.0f && c.y <= 0.0f && c.z <= 0.0f; }

/* A value fit to accumulate: finite and not negative. Anything else is dropped whole
 * (counted by the caller if it wants), so no NaN or Inf ever reaches a film buffer. */
inline bool is_valid_radiance(float3 c) {
  return isfinite(c.x) && isfinite(c.y) && isfinite(c.z) && c.x >= 0.0f && c.y >= 0.0f && c.z >= 0.0f;
}

/* Orthonormal basis around a unit normal (Duff et al. 2017, branchless). */
typedef struct {
  float3 t, b, n;
} Frame;

inline Frame frame_from_normal(float3 n) {
  float s = n.z >= 0.0f ? 1.0f : -1.0f;
  float a = -1.0f / (s + n.z);
  float b = n.x * n.y * a;
  Frame f;
  f.t = (float3)(1.0f + s * n.x * n.x * a, s * b, -s * n.x);
  f.b = (float3)(b, s + n.y * n.y * a, -n.y);
  f.n = n;
  return f;
}

/* Frame from a normal and a tangent hint (normal mapping): the tangent is
 * orthogonalised against n; a degenerate hint falls back to frame_from_normal. */
inline Frame frame_from_normal_tangent(float3 n, float3 t_hint) {
  float3 t = t_hint - n * dot(n, t_hint);
  float len = length(t);
  if (!(len > 1e-6f)) return frame_from_normal(n);
  Frame f;
  f.n = n;
  f.t = t / len;
  f.b = cross(n, f.t);
  return f;
}

inline float3 to_local(const Frame* f, float3 v) { return (float3)(dot(v, f->t), dot(v, f->b), dot(v, f->n)); }
inline float3 to_world(const Frame* f, float3 v) { return f->t * v.x + f->b * v.y + f->n * v.z; }

/* Power heuristic with exponent 2, written to stay finite when a pdf is huge. */
inline float power_heuristic(float pa, float pb) {
  if (pa <= 0.0f) return 0.0f;
  if (!isfinite(pa)) return 1.0f;
  float r = pb / pa;
  return 1.0f / (1.0f + r * r);
}

/* Offsets a ray origin off a surface along the geometric normal, to the side the ray
 * leaves towards, so the next intersection does not find the same surface again. */
inline float3 offset_ray_origin(float3 p, float3 ng, float3 dir, float eps) {
  return p + ng * (dot(ng, dir) >= 0.0f ? eps : -eps);
}

#endif
