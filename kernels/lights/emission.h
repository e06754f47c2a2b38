/* Emission sampling for light sub-paths (light tracing, IBPT), and the density with
 * which emission reaches a given receiver, which bidirectional MIS needs from the camera
 * side.
 *
 * Distant lights (directional, environment) emit parallel rays from a disk of the scene's
 * bounding radius R placed outside the bounding sphere, perpendicular to the direction of
 * travel: the disk's 1 / (pi R^2) is their positional density. */
#ifndef SL_EMISSION_H
#define SL_EMISSION_H

typedef struct {
  float3 p;       /* where the light sub-path starts */
  float3 n;       /* triangle lights: the face the light leaves through; else 0 */
  float3 w;       /* direction of travel */
  float3 beta;    /* Le |cos| / (pdf_vertex pdf_dir): the sub-path's initial weight */
  float2 b;       /* triangle lights: barycentrics of p */
  float pdf_vertex; /* light_pdf_vertex of the light (f_0 of the MIS recursion) */
  float pdf_dir;  /* finite lights: solid-angle pdf of w; distant lights: 1 / (pi R^2) */
  int index;      /* the light */
  int type;
} LightEmission;

inline bool light_is_distant(int type) { return type == SL_LIGHT_DIRECTIONAL || type == SL_LIGHT_ENVIRONMENT; }

/* Picks a light by power, a point and a direction, from the light stream. */
inline bool light_sample_emission(const SceneData* s, SampleSource* ss, LightEmission* e) {
  if (s->g->num_lights <= 0) return false;
  int index = light_select(s, sample_1d(ss, SL_STREAM_LIGHT, SL_DIM_LIGHT_SELECT));
  const __global Light* l = &s->lights[index];
  float2 up = sample_2d(ss, SL_STREAM_LIGHT, SL_DIM_LIGHT_POS);
  float2 ud = sample_2d(ss, SL_STREAM_LIGHT, SL_DIM_LIGHT_DIR);
  e->index = index;
  e->type = l->type;
  /* The environment's depends on the direction it samples: set below. */
  e->pdf_vertex = l->type == SL_LIGHT_ENVIRONMENT ? 1.0f : light_pdf_vertex(s, l, (float3)(0.0f));
  e->n = (float3)(0.0f);
  e->b = (float2)(0.0f);
  if (!(e->pdf_vertex > 0.0f)) return false;
  if (l->type == SL_LIGHT_TRIANGLE) {
    const __global Triangle* t = &s->tris[l->triangle];
    float2 b = uniform_triangle(up);
    float3 e1 = f4to3(t->e1), e2 = f4to3(t->e2);
    float3 ng = normalize(cross(e1, e2));
    float side_pdf = 1.0f;
    if (l->two_sided) {
      /* One of the two faces, each with probability 1/2; ud.x is reused rescaled. */
      side_pdf = 0.5f;
      if (ud.x < 0.5f) {
        ud.x *= 2.0f;
      } else {
        ud.x = (ud.x - 0.5f) * 2.0f;
        ng = -ng;
      }
      ud.x = fmin(ud.x, 0.99999994f);
    }
    e->p = f4to3(t->v0) + e1 * b.x + e2 * b.y;
    e->n = ng;
    e->b = b;
    float3 wl = cosine_hemisphere(ud);
    Frame f = frame_from_normal(ng);
    e->w = to_world(&f, wl);
    e->pdf_dir = side_pdf * wl.z * SL_INV_PI;
    float3 le = triangle_light_radiance(s, l, b.x, b.y, ng, e->w);
    e->beta = le * (wl.z / (e->pdf_vertex * e->pdf_dir));
    return e->pdf_dir > 0.0f && !is_black(e->beta) && is_valid_radiance(e->beta);
  }
  if (light_is_distant(l->type)) {
#if defined(SL_FEATURE_PUNCTUAL_LIGHTS) || defined(SL_FEATURE_ENVIRONMENT)
    float R = s->g->scene_radius;
    float pdf_w = 1.0f;
    float3 w = f4to3(l->direction), le = f4to3(l->radiance);
    if (l->type == SL_LIGHT_ENVIRONMENT) {
      float3 d = env_sample(s, ud, &pdf_w); /* towards the environment; light travels along -d */
      w = -d;
      le = env_radiance(s, d);
      e->pdf_vertex = l->pdf_select * pdf_w;
      if (!(pdf_w > 0.0f)) return false;
    }
    Frame f = frame_from_normal(w);
    float2 d = concentric_disk(up);
    e->p = f4to3(s->g->scene_center) - w * R + (f.t * d.x + f.b * d.y) * R;
    e->w = w;
    e->pdf_dir = 1.0f / (SL_PI * R * R);
    /* Directional: irradiance E over the disk area; environment: radiance L per
     * direction and per unit disk area. */
    e->beta = le / (l->pdf_select * pdf_w * e->pdf_dir);
    return R > 0.0f && is_valid_radiance(e->beta) && !is_black(e->beta);
#else
    return false;
#endif
  }
#ifdef SL_FEATURE_PUNCTUAL_LIGHTS
  e->p = f4to3(l->position);
  float3 intensity = f4to3(l->radiance);
  if (l->type == SL_LIGHT_SPOT) {
    /* Uniform in the outer cone. */
    float cos_t = 1.0f - ud.x * (1.0f - l->cos_outer);
    float sin_t = sqrt(fmax(0.0f, 1.0f - cos_t * cos_t));
    float phi = 2.0f * SL_PI * ud.y;
    Frame f = frame_from_normal(f4to3(l->direction));
    e->w = to_world(&f, (float3)(sin_t * cos(phi), sin_t * sin(phi), cos_t));
    e->pdf_dir = 1.0f / (2.0f * SL_PI * fmax(1.0f - l->cos_outer, 1e-7f));
    intensity *= spot_falloff(l, e->w);
  } else {
    e->w = uniform_sphere(ud);
    e->pdf_dir = SL_INV_4PI;
  }
  e->beta = intensity / (l->pdf_select * e->pdf_dir);
  return !is_black(e->beta) && is_valid_radiance(e->beta);
#else
  return false;
#endif
}

/* Density, per unit area at a receiver x, with which light `l` emits towards x:
 * w is the unit direction of travel from the light vertex (normal ny for triangles) to x,
 * d2 the squared distance (ignored for distant lights) and cos_x = |n_x . w|. This is the
 * f_1 factor of the light strategy's pdf. */
inline float light_emit_density(const SceneData* s, const __global Light* l, float3 ny, float3 w, float d2,
                                float cos_x) {
  if (l->type == SL_LIGHT_TRIANGLE) {
    float c = dot(ny, w);
    if (!l->two_sided && c <= 0.0f) return 0.0f;
    float pdf = fabs(c) * SL_INV_PI * (l->two_sided ? 0.5f : 1.0f);
    return pdf * cos_x / d2;
  }
  if (light_is_distant(l->type)) return cos_x / (SL_PI * sqr(s->g->scene_radius));
#ifdef SL_FEATURE_PUNCTUAL_LIGHTS
  if (l->type == SL_LIGHT_SPOT) {
    if (dot(f4to3(l->direction), w) < l->cos_outer) return 0.0f;
    return cos_x / (d2 * 2.0f * SL_PI * fmax(1.0f - l->cos_outer, 1e-7f));
  }
  return cos_x * SL_INV_4PI / d2;
#else
  return 0.0f;
#endif
}

#endif
