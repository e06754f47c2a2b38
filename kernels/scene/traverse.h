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

/* Moller-Trumbore on the four triangles of a leaf group at once: g points at the group's
 * nine rows (v0.x .. e2.z, lane j = triangle j; see BvhNode). Returns the lanes whose
 * triangle is hit at 0 < t < tmax as a mask (-1), with t and the barycentrics of v1 and
 * v2. Both faces count. The tests are made on the numerators scaled by the sign of det
 * (a multiplication by +-1, exact) against |det|, so that the division is paid only when
 * some lane hits; lane by lane this is the arithmetic of a one-triangle test. */
inline int4 intersect_group(const __global float4* g, float3 o, float3 d, float tmax, float4* t_out,
                            float4* b1_out, float4* b2_out) {
  float4 v0x = g[0], v0y = g[1], v0z = g[2];
  float4 e1x = g[3], e1y = g[4], e1z = g[5];
  float4 e2x = g[6], e2y = g[7], e2z = g[8];
  /* p = d x e2, det = e1 . p */
  float4 px = d.y * e2z - d.z * e2y, py = d.z * e2x - d.x * e2z, pz = d.x * e2y - d.y * e2x;
  float4 det = e1x * px + e1y * py + e1z * pz;
  float4 sgn = select((float4)(-1.0f), (float4)(1.0f), det > 0.0f), adet = fabs(det);
  float4 sx = o.x - v0x, sy = o.y - v0y, sz = o.z - v0z;
  float4 u = (sx * px + sy * py + sz * pz) * sgn;
  /* q = s x e1 */
  float4 qx = sy * e1z - sz * e1y, qy = sz * e1x - sx * e1z, qz = sx * e1y - sy * e1x;
  float4 v = (d.x * qx + d.y * qy + d.z * qz) * sgn;
  float4 tn = (e2x * qx + e2y * qy + e2z * qz) * sgn;
  /* det = 0 (also the zero triangles of padding lanes) fails tn < tmax * adet = 0. */
  int4 ok = (u >= 0.0f) & (u <= adet) & (v >= 0.0f) & (u + v <= adet) & (tn > 0.0f) & (tn < tmax * adet);
  if (!any(ok)) return ok;
  float4 inv = 1.0f / adet;
  float4 t = tn * inv;
  *t_out = t;
  *b1_out = u * inv;
  *b2_out = v * inv;
  return ok & (t < tmax); /* tmax * adet may round up */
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

/* One lane of a group's answer: a hit nearer than the closest so far (lanes are taken in
 * order, so of equal distances the first triangle wins, as in a one-by-one loop). */
#define SL_LANE(M, T, B1, B2, I, ANY_HIT)                                                    \
  if ((M) && (T) < hit->t && SL_ALPHA_OK(I, B1, B2)) {                                        \
    hit->t = (T); hit->b1 = (B1); hit->b2 = (B2); hit->tri = (I);                             \
    if (ANY_HIT) return true;                                                                 \
  }

/* Tests the triangles of one leaf (child code CODE < 0), four at a time, keeping the
 * closest hit; ANY_HIT returns at the first. */
#define SL_LEAF_LOOP(CODE, ANY_HIT)                                                           \
  {                                                                                           \
    const __global float4* blk_ = units + ~(CODE);                                            \
    int4 hdr_ = as_int4(blk_[0]);                                                             \
    for (int g_ = 0; g_ < hdr_.y; g_ += 4) {                                                  \
      float4 t_, u_, v_;                                                                      \
      int4 m_ = intersect_group(blk_ + 1 + (g_ >> 2) * SL_BVH_LEAF_GROUP_UNITS, o, d, hit->t,  \
                                &t_, &u_, &v_);                                               \
      if (any(m_)) {                                                                          \
        if ((ANY_HIT) && !SL_HAS_ALPHA) return true;                                          \
        int i_ = hdr_.x + g_;                                                                 \
        SL_LANE(m_.x, t_.x, u_.x, v_.x, i_, ANY_HIT)                                          \
        SL_LANE(m_.y, t_.y, u_.y, v_.y, i_ + 1, ANY_HIT)                                      \
        SL_LANE(m_.z, t_.z, u_.z, v_.z, i_ + 2, ANY_HIT)                                      \
        SL_LANE(m_.w, t_.w, u_.w, v_.w, i_ + 3, ANY_HIT)                                      \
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
  const __global float4* units = (const __global float4*)s->nodes;                           \
  float3 inv_d = safe_inverse(d);                                                             \
  int stack[SL_STACK_SIZE];                                                                   \
  float stack_t[SL_STACK_SIZE];                                                               \
  int sp = 0;                                                                                 \
  int node = 0;                                                                               \
  for (;;) {                                                                                  \
    if (node >= 0) {                                                                          \
      const __global BvhNode* n = (const __global BvhNode*)(units + node);                    \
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
#define SL_ALPHA_OK(i, b1, b2) alpha_passes(s, i, b1, b2)
#define SL_HAS_ALPHA 1
#else
#define SL_ALPHA_OK(i, b1, b2) true
#define SL_HAS_ALPHA 0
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
