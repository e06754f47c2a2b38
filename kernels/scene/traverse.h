/* Ray traversal of the 4-wide BVH (BvhNode): closest hit for path vertices, any hit for
 * shadow rays. Triangles are tested with Moller-Trumbore, both faces. */
#ifndef SL_TRAVERSE_H
#define SL_TRAVERSE_H

/* Entries of the traversal stack; src/accel/bvh.cpp limits the tree's depth so that no
 * ray needs more (Bvh::stack_need). */
#define SL_STACK_SIZE 96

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
  /* The tests are made on the numerators scaled by the sign of det (a multiplication by
   * +-1, exact) against |det|, so the division is paid only for a hit. */
  float sgn = det > 0.0f ? 1.0f : -1.0f, adet = fabs(det);
  float3 s = o - v0;
  float u = dot(s, p) * sgn;
  if (u < 0.0f || u > adet) return false;
  float3 q = cross(s, e1);
  float v = dot(d, q) * sgn;
  if (v < 0.0f || u + v > adet) return false;
  float tn = dot(e2, q) * sgn;
  if (!(tn > 0.0f && tn < tmax * adet)) return false;
  float inv = 1.0f / adet;
  float t = tn * inv;
  if (!(t < tmax)) return false; /* tmax * adet may round up */
  *t_out = t;
  *b1_out = u * inv;
  *b2_out = v * inv;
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

inline float3 safe_inverse(float3 d) {
  return (float3)(fabs(d.x) > 1e-20f ? 1.0f / d.x : copysign(1e20f, d.x),
                  fabs(d.y) > 1e-20f ? 1.0f / d.y : copysign(1e20f, d.y),
                  fabs(d.z) > 1e-20f ? 1.0f / d.z : copysign(1e20f, d.z));
}

/* Slab test of a node's four boxes at once; lane i is child i's entry distance, or
 * SL_INF when the ray misses that box within (0, tmax). The near plane of each axis is
 * picked by the sign of the direction once per node (a select of whole rows) instead of
 * a min and max per lane. Unused lanes are left to the caller (their child code). */
inline float4 node_entry(const __global BvhNode* n, float3 o, float3 inv_d, float tmax) {
  float4 nx = inv_d.x >= 0.0f ? n->min_x : n->max_x, fx = inv_d.x >= 0.0f ? n->max_x : n->min_x;
  float4 ny = inv_d.y >= 0.0f ? n->min_y : n->max_y, fy = inv_d.y >= 0.0f ? n->max_y : n->min_y;
  float4 nz = inv_d.z >= 0.0f ? n->min_z : n->max_z, fz = inv_d.z >= 0.0f ? n->max_z : n->min_z;
  float4 tnx = (nx - o.x) * inv_d.x, tfx = (fx - o.x) * inv_d.x;
  float4 tny = (ny - o.y) * inv_d.y, tfy = (fy - o.y) * inv_d.y;
  float4 tnz = (nz - o.z) * inv_d.z, tfz = (fz - o.z) * inv_d.z;
  float4 enter = fmax(fmax(tnx, tny), fmax(tnz, (float4)(0.0f)));
  float4 leave = fmin(fmin(tfx, tfy), fmin(tfz, (float4)(tmax)));
  return select((float4)(SL_INF), enter, enter <= leave);
}

/* Tests the triangles of one leaf (child code CODE < 0), keeping the closest hit. */
#define SL_LEAF_LOOP(CODE, ANY_HIT)                                                           \
  {                                                                                           \
    int first_ = (~(CODE)) >> SL_BVH_LEAF_BITS;                                               \
    int end_ = first_ + ((~(CODE)) & ((1 << SL_BVH_LEAF_BITS) - 1)) + 1;                      \
    for (int i = first_; i < end_; ++i) {                                                     \
      float t, b1, b2;                                                                        \
      if (intersect_triangle(&s->tris[i], o, d, hit->t, &t, &b1, &b2) && SL_ALPHA_OK(i)) {     \
        hit->t = t; hit->b1 = b1; hit->b2 = b2; hit->tri = i;                                 \
        if (ANY_HIT) return true;                                                             \
      }                                                                                       \
    }                                                                                         \
  }

/* One lane of a node: a child the ray enters joins the list of those to visit. */
#define SL_COLLECT(LANE)                                                                      \
  if (te.LANE < SL_INF && n->child.LANE != SL_BVH_EMPTY) {                                    \
    kt[k] = te.LANE;                                                                          \
    kc[k] = n->child.LANE;                                                                    \
    ++k;                                                                                      \
  }

/* Shared traversal loop. ANY_HIT stops at the first hit (shadow rays). A node's children
 * that the ray enters are visited nearest first (closest hit: the nearest hit found
 * early shortens tmax for the rest); the others wait on the stack with their entry
 * distance, and an entry farther than the closest hit found since it was pushed is
 * dropped when popped. Leaves go through the stack like inner nodes, so that they too are
 * visited in order. Shadow rays take the children in node order: any hit will do. */
#define SL_TRAVERSE_BODY(ANY_HIT)                                                             \
  float3 inv_d = safe_inverse(d);                                                             \
  int stack[SL_STACK_SIZE];                                                                   \
  float stack_t[SL_STACK_SIZE];                                                               \
  int sp = 0;                                                                                 \
  int node = 0;                                                                               \
  for (;;) {                                                                                  \
    if (node >= 0) {                                                                          \
      const __global BvhNode* n = &s->nodes[node];                                            \
      float4 te = node_entry(n, o, inv_d, hit->t);                                            \
      float kt[SL_BVH_WIDTH];                                                                 \
      int kc[SL_BVH_WIDTH];                                                                   \
      int k = 0;                                                                              \
      SL_COLLECT(x) SL_COLLECT(y) SL_COLLECT(z) SL_COLLECT(w)                                  \
      if (k > 0) {                                                                            \
        if (!(ANY_HIT) && k > 1) {                                                            \
          /* Insertion sort, farthest first: the nearest ends last, visited next. */          \
          for (int a = 1; a < k; ++a) {                                                       \
            float ta = kt[a];                                                                 \
            int ca = kc[a];                                                                   \
            int b = a - 1;                                                                    \
            while (b >= 0 && kt[b] < ta) {                                                    \
              kt[b + 1] = kt[b];                                                              \
              kc[b + 1] = kc[b];                                                              \
              --b;                                                                            \
            }                                                                                 \
            kt[b + 1] = ta;                                                                   \
            kc[b + 1] = ca;                                                                   \
          }                                                                                   \
        }                                                                                     \
        for (int a = 0; a < k - 1; ++a)                                                       \
          if (sp < SL_STACK_SIZE) {                                                           \
            stack[sp] = kc[a];                                                                \
            stack_t[sp++] = kt[a];                                                            \
          }                                                                                   \
        node = kc[k - 1];                                                                     \
        continue;                                                                             \
      }                                                                                       \
    } else {                                                                                  \
      SL_LEAF_LOOP(node, ANY_HIT)                                                             \
    }                                                                                         \
    /* Pop the next entry still nearer than the closest hit. */                               \
    bool more = false;                                                                        \
    while (sp > 0) {                                                                          \
      --sp;                                                                                   \
      if (stack_t[sp] < hit->t) {                                                             \
        node = stack[sp];                                                                     \
        more = true;                                                                          \
        break;                                                                                \
      }                                                                                       \
    }                                                                                         \
    if (!more) break;                                                                         \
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
