/* Lights: selection in proportion to power, sampling a point or direction for
 * next-event estimation, and the pdf of having sampled an emitter a path hit. */
#ifndef SL_LIGHTS_H
#define SL_LIGHTS_H

typedef struct {
  float3 wi;      /* unit direction from the shading point to the light */
  float dist;     /* distance to the light point (SL_INF for distant lights) */
  float3 li;      /* incident radiance (or intensity / dist^2 for point lights) */
  float pdf;      /* solid-angle pdf including the selection probability; for delta
                     lights the selection probability alone */
  int delta;      /* point, spot, directional: cannot be hit by a BSDF sample */
  float3 p;       /* the point on the light (triangle, point, spot) */
  float3 n;       /* triangle lights: the geometric normal at p */
  float2 b;       /* triangle lights: barycentrics of p */
} LightSample;

/* Picks a light by the cdf of their powers (binary search). */
inline int light_select(const SceneData* s, float u) {
  int lo = 0, hi = s->g->num_lights - 1;
  while (lo < hi) {
    int mid = (lo + hi) >> 1;
    if (u < s->light_cdf[mid + 1]) hi = mid;
    else lo = mid + 1;
  }
  return lo;
}

/* Emission of a point (b1, b2) of an emissive triangle towards direction w_out. */
inline float3 triangle_light_radiance(const SceneData* s, const __global Light* l, float b1, float b2, float3 ng,
                                      float3 w_out) {
  if (!l->two_sided && dot(ng, w_out) <= 0.0f) return (float3)(0.0f);
#ifdef SL_FEATURE_TEXTURES
  const __global TriangleInfo* info = &s->tri_info[l->triangle];
  const __global Material* m = &s->mats[info->material];
  if (SL_HAS_TEX(m, SL_TEX_EMISSIVE)) return material_emission(s, m, interpolate_uv(s, info, b1, b2));
#endif
  return f4to3(l->radiance);
}

#ifdef SL_FEATURE_PUNCTUAL_LIGHTS
/* glTF spot falloff: smooth between the outer and inner cone. */
inline float spot_falloff(const __global Light* l, float3 w_from_light) {
  float cd = dot(f4to3(l->direction), w_from_light);
  if (cd <= l->cos_outer) return 0.0f;
  if (cd >= l->cos_inner) return 1.0f;
  float t = (cd - l->cos_outer) / fmax(l->cos_inner - l->cos_outer, 1e-6f);
  return t * t;
}
#endif

/* Samples light `index` as seen from p. False when it sends nothing towards p. */
inline bool light_sample_li(const SceneData* s, int index, float3 p, float2 u, LightSample* ls) {
  const __global Light* l = &s->lights[index];
  ls->delta = 0;
  ls->p = ls->n = (float3)(0.0f);
  ls->b = (float2)(0.0f);
  if (l->type == SL_LIGHT_TRIANGLE) {
    const __global Triangle* t = &s->tris[l->triangle];
    float2 b = uniform_triangle(u);
    float3 e1 = f4to3(t->e1), e2 = f4to3(t->e2);
    float3 q = f4to3(t->v0) + e1 * b.x + e2 * b.y;
    float3 ng = normalize(cross(e1, e2));
    float3 v = q - p;
    float d2 = dot(v, v);
    if (!(d2 > 0.0f)) return false;
    float d = sqrt(d2);
    ls->wi = v / d;
    ls->dist = d;
    ls->p = q;
    ls->n = ng;
    ls->b = b;
    float cos_l = fabs(dot(ng, ls->wi));
    if (!(cos_l > 1e-7f) || !(l->area > 0.0f)) return false;
    ls->li = triangle_light_radiance(s, l, b.x, b.y, ng, -ls->wi);
    ls->pdf = l->pdf_select * d2 / (l->area * cos_l);
    return !is_black(ls->li) && isfinite(ls->pdf);
  }
#ifdef SL_FEATURE_ENVIRONMENT
  if (l->type == SL_LIGHT_ENVIRONMENT) {
    float pdf_w;
    ls->wi = env_sample(s, u, &pdf_w);
    ls->dist = SL_INF;
    ls->li = env_radiance(s, ls->wi);
    ls->pdf = l->pdf_select * pdf_w;
    return ls->pdf > 0.0f && !is_black(ls->li);
  }
#endif
#ifdef SL_FEATURE_PUNCTUAL_LIGHTS
  ls->delta = 1;
  ls->pdf = l->pdf_select;
  if (l->type == SL_LIGHT_DIRECTIONAL) {
    ls->wi = -f4to3(l->direction);
    ls->dist = SL_INF;
    ls->li = f4to3(l->radiance);
    return true;
  }
  ls->p = f4to3(l->position);
  float3 v = ls->p - p;
  float d2 = dot(v, v);
  if (!(d2 > 0.0f)) return false;
  float d = sqrt(d2);
  ls->wi = v / d;
  ls->dist = d;
  ls->li = f4to3(l->radiance) / d2;
  if (l->type == SL_LIGHT_SPOT) ls->li *= spot_falloff(l, -ls->wi);
  return !is_black(ls->li);
#else
  return false;
#endif
}

/* Solid-angle pdf (selection included) that light sampling from p would have chosen the
 * point q (normal ng) on emissive triangle light `index`. */
inline float light_pdf_triangle(const SceneData* s, int index, float3 p, float3 q, float3 ng) {
  const __global Light* l = &s->lights[index];
  float3 v = q - p;
  float d2 = dot(v, v);
  float cos_l = fabs(dot(ng, v)) * rsqrt(d2);
  if (!(cos_l > 1e-7f)) return 0.0f;
  return l->pdf_select * d2 / (l->area * cos_l);
}

/* The density with which light selection picks the light vertex itself: per unit area on
 * a triangle, per unit solid angle of the direction d towards the environment (unused for
 * the others), the bare selection probability for lights that are a delta in position or
 * direction (it cancels between the two strategies that can sample them). Bidirectional
 * MIS uses it as the light vertex's pdf. */
inline float light_pdf_vertex(const SceneData* s, const __global Light* l, float3 d) {
  if (l->type == SL_LIGHT_TRIANGLE) return l->area > 0.0f ? l->pdf_select / l->area : 0.0f;
  if (l->type == SL_LIGHT_ENVIRONMENT) return l->pdf_select * env_pdf(s, d);
  return l->pdf_select;
}

#endif
