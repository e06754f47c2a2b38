/* Ray traversal of the binary BVH: closest hit for path vertices, any hit for shadow
 * rays. Triangles are tested with Moller-Trumbore, both faces. */
#ifndef SL_TRAVERSE_H
#define SL_TRAVERSE_H

#define SL_STACK_SIZE 64

typedef struct {
  float t;
  float b1, b2; /* barycentrics of v1 and v2 */
  int tri;      /* -1: no hit */
} Hit;

inline bool intersect_triangle(const __global Triangle* tri, float3 o, float3 d, float tmax, float* t_out,
                               float* b1_out, float* b2_out) {
  float3 v0 = f4to3(tri->v0), e1 = f4to3(tri->e1), e2 = f4to3(tri->e2);
  float3 p = cross(d, e2);
  float det = dot(e1, p);
  if (det == 0.0f) return false;
  float inv = 1.0f / det;
  float3 s = o - v0;
  float b1 = dot(s, p) * inv;
  if (b1 < 0.0f || b1 > 1.0f) return false;
  float3 q = cross(s, e1);
  float b2 = dot(d, q) * inv;
  if (b2 < 0.0f || b1 + b2 > 1.0f) return false;
  float t = dot(e2, q) * inv;
  if (!(t > 0.0f && t < tmax)) return false;
  *t_out = t;
  *b1_out = b1;
  *b2_out = b2;
  return true;
}

#ifdef SL_FEATURE_ALPHA_MASK
/* Alpha MASK: a hit where base colour alpha is below the cutoff does not count. */
inline bool alpha_passes(const SceneData* s, int tri, float b1, float b2) {
  const __global TriangleInfo* info = &s->tri_info[tri];
  const __global Material* m = &s->mats[info->material];
  if (!(m->flags & SL_MAT_ALPHA_MASK)) return true;
  float a = m->base_color.w;
#ifdef SL_FEATURE_TEXTURES
  if (SL_HAS_TEX(m, SL_TEX_BASE_COLOR) && (info->flags & SL_TRI_HAS_UV0)) {
    float b0 = 1.0f - b1 - b2;
    float4 uv = s->verts[info->v[0]].uv * b0 + s->verts[info->v[1]].uv * b1 + s->verts[info->v[2]].uv * b2;
    a *= texture_lookup(s, &m->tex[SL_TEX_BASE_COLOR], uv).w;
  }
#endif
  return a >= m->alpha_cutoff;
}
#endif

/* Slab test; returns the entry distance or SL_INF when the box is missed. */
inline float box_entry(const __global float* bmin, const __global float* bmax, float3 o, float3 inv_d, float tmax) {
  float3 t0 = (farr3(bmin) - o) * inv_d;
  float3 t1 = (farr3(bmax) - o) * inv_d;
  float3 tn = fmin(t0, t1), tf = fmax(t0, t1);
  float enter = fmax(fmax(tn.x, tn.y), fmax(tn.z, 0.0f));
  float leave = fmin(fmin(tf.x, tf.y), fmin(tf.z, tmax));
  return enter <= leave ? enter : SL_INF;
}

inline float3 safe_inverse(float3 d) {
  return (float3)(fabs(d.x) > 1e-20f ? 1.0f / d.x : copysign(1e20f, d.x),
                  fabs(d.y) > 1e-20f ? 1.0f / d.y : copysign(1e20f, d.y),
                  fabs(d.z) > 1e-20f ? 1.0f / d.z : copysign(1e20f, d.z));
}

/* Tests the triangles of one leaf, keeping the closest hit in *hit. */
#define SL_LEAF_LOOP(FIRST, COUNT, ANY_HIT)                                                   \
  {                                                                                           \
    for (int i = (FIRST); i < (FIRST) + (COUNT); ++i) {                                       \
      float t, b1, b2;                                                                        \
      if (intersect_triangle(&s->tris[i], o, d, hit->t, &t, &b1, &b2) && SL_ALPHA_OK(i)) {     \
        hit->t = t; hit->b1 = b1; hit->b2 = b2; hit->tri = i;                                 \
        if (ANY_HIT) return true;                                                             \
      }                                                                                       \
    }                                                                                         \
  }

/* Shared traversal loop. ANY_HIT stops at the first hit (shadow rays). */
#define SL_TRAVERSE_BODY(ANY_HIT)                                                             \
  float3 inv_d = safe_inverse(d);                                                             \
  int stack[SL_STACK_SIZE];                                                                   \
  int sp = 0;                                                                                 \
  int node = 0;                                                                               \
  for (;;) {                                                                                  \
    const __global BvhNode* n = &s->nodes[node];                                              \
    float tl = box_entry(n->lmin, n->lmax, o, inv_d, hit->t);                                 \
    float tr = box_entry(n->rmin, n->rmax, o, inv_d, hit->t);                                 \
    int next_l = -1, next_r = -1;                                                             \
    if (tl < SL_INF) {                                                                        \
      if (n->left_count > 0) SL_LEAF_LOOP(n->left, n->left_count, ANY_HIT)                    \
      else next_l = n->left;                                                                  \
    }                                                                                         \
    if (tr < SL_INF) {                                                                        \
      if (n->right_count > 0) SL_LEAF_LOOP(n->right, n->right_count, ANY_HIT)                 \
      else next_r = n->right;                                                                 \
    }                                                                                         \
    if (next_l >= 0 && next_r >= 0) {                                                         \
      /* Visit the nearer child first; the farther waits on the stack. */                     \
      if (tr < tl) { int tmp = next_l; next_l = next_r; next_r = tmp; }                       \
      if (sp < SL_STACK_SIZE) stack[sp++] = next_r;                                           \
      node = next_l;                                                                          \
    } else if (next_l >= 0) {                                                                 \
      node = next_l;                                                                          \
    } else if (next_r >= 0) {                                                                 \
      node = next_r;                                                                          \
    } else {                                                                                  \
      if (sp == 0) break;                                                                     \
      node = stack[--sp];                                                                     \
    }                                                                                         \
  }

#ifdef SL_FEATURE_ALPHA_MASK
#define SL_ALPHA_OK(i) alpha_passes(s, i, b1, b2)
#else
#define SL_ALPHA_OK(i) true
#endif

/* Closest hit along o + t d, 0 < t < tmax. hit->tri = -1 when nothing is hit. */
inline bool intersect_closest(const SceneData* s, float3 o, float3 d, float tmax, Hit* hit) {
  hit->t = tmax;
  hit->tri = -1;
  hit->b1 = hit->b2 = 0.0f;
  SL_TRAVERSE_BODY(false)
  return hit->tri >= 0;
}

/* True when anything blocks o + t d for 0 < t < tmax. */
inline bool occluded(const SceneData* s, float3 o, float3 d, float tmax) {
  Hit h;
  Hit* hit = &h;
  hit->t = tmax;
  hit->tri = -1;
  SL_TRAVERSE_BODY(true)
  return false;
}

/* Whether the segment from surface point p (geometric normal ng) to the point q is free.
 * The ray starts off the surface, on q's side, and is aimed at q from there: aiming along
 * the direction from p instead would, at grazing angles to q's surface, meet that surface
 * up to a few epsilons before the end and call an emitter's own point occluded. */
inline bool segment_unoccluded(const SceneData* s, float3 p, float3 ng, float3 q, float eps) {
  float3 po = offset_ray_origin(p, ng, q - p, eps);
  float3 v = q - po;
  float len = length(v);
  if (!(len > 0.0f)) return true;
  return !occluded(s, po, v / len, len * (1.0f - 1e-4f) - eps);
}

#endif
