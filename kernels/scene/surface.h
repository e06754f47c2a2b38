/* A ray's hit turned into what shading needs: position, normals, frame, the material's
 * BSDF parameters with textures applied, and emitted radiance. */
#ifndef SL_SURFACE_H
#define SL_SURFACE_H

typedef struct {
  float3 p;
  float3 ng;  /* geometric normal; for opaque surfaces turned towards the incoming ray,
                 for transmissive ones the outward (front-face) normal */
  float3 ns;  /* shading normal, on the same side as ng */
  Frame frame;
  float4 uv;
  int tri;
  int material;
  int front;  /* the ray hit the front (counter-clockwise) face */
  BsdfParams bsdf;
  float3 emission; /* radiance emitted towards the incoming ray (0 if none) */
} SurfaceHit;

inline float4 interpolate_uv(const SceneData* s, const __global TriangleInfo* info, float b1, float b2) {
  float b0 = 1.0f - b1 - b2;
  return s->verts[info->v[0]].uv * b0 + s->verts[info->v[1]].uv * b1 + s->verts[info->v[2]].uv * b2;
}

/* Emission of a material at a uv (emissive texture applied). */
inline float3 material_emission(const SceneData* s, const __global Material* m, float4 uv) {
  float3 e = f4to3(m->emission);
#ifdef SL_FEATURE_TEXTURES
  if (SL_HAS_TEX(m, SL_TEX_EMISSIVE)) e *= f4to3(texture_lookup(s, &m->tex[SL_TEX_EMISSIVE], uv));
#endif
  return e;
}

/* The index of refraction and the dielectric specular layer's F0, which follows from it
 * (without KHR_materials_specular every dielectric has the default layer). Dispersion
 * sets it again per wavelength (integrators/dispersion.h). */
inline void bsdf_set_ior(BsdfParams* b, const __global Material* m, float ior) {
  b->ior = clamp(ior, 1.0f, 5.0f);
  float f0 = sqr((b->ior - 1.0f) / (b->ior + 1.0f));
#ifdef SL_FEATURE_SPECULAR
  b->spec_f0 = clamp(f0 * f4to3(m->specular), 0.0f, 1.0f);
#else
  b->spec_f0 = (float3)(f0);
#endif
}

/* BSDF parameters of a material at a uv, and (with anisotropy) the direction of the
 * larger roughness in the tangent frame (tangent, bitangent), rotated as
 * KHR_materials_anisotropy says: alpha along it mix(r^2, 1, strength^2), across r^2. */
inline BsdfParams material_bsdf(const SceneData* s, const __global Material* m, float4 uv, float2* aniso_dir) {
  BsdfParams b;
  float3 base = f4to3(m->base_color);
  float metallic = m->metallic, roughness = m->roughness;
  float transmission = 0.0f, clearcoat = 0.0f, cc_roughness = 0.0f;
#ifdef SL_FEATURE_TRANSMISSION
  transmission = m->transmission;
#endif
#ifdef SL_FEATURE_CLEARCOAT
  clearcoat = m->clearcoat;
  cc_roughness = m->clearcoat_roughness;
#endif
#ifdef SL_FEATURE_TEXTURES
  if (SL_HAS_TEX(m, SL_TEX_BASE_COLOR)) base *= f4to3(texture_lookup(s, &m->tex[SL_TEX_BASE_COLOR], uv));
  if (SL_HAS_TEX(m, SL_TEX_METALLIC_ROUGHNESS)) {
    float4 mr = texture_lookup(s, &m->tex[SL_TEX_METALLIC_ROUGHNESS], uv);
    roughness *= mr.y;
    metallic *= mr.z;
  }
#ifdef SL_FEATURE_TRANSMISSION
  if (SL_HAS_TEX(m, SL_TEX_TRANSMISSION)) transmission *= texture_lookup(s, &m->tex[SL_TEX_TRANSMISSION], uv).x;
#endif
#ifdef SL_FEATURE_CLEARCOAT
  if (SL_HAS_TEX(m, SL_TEX_CLEARCOAT)) clearcoat *= texture_lookup(s, &m->tex[SL_TEX_CLEARCOAT], uv).x;
  if (SL_HAS_TEX(m, SL_TEX_CLEARCOAT_ROUGHNESS))
    cc_roughness *= texture_lookup(s, &m->tex[SL_TEX_CLEARCOAT_ROUGHNESS], uv).y;
#endif
#endif
  b.base = clamp(base, 0.0f, 1.0f);
  b.metallic = clamp(metallic, 0.0f, 1.0f);
  b.alpha = sqr(clamp(roughness, 0.0f, 1.0f));
  b.transmission = clamp(transmission, 0.0f, 1.0f);
  b.clearcoat = clamp(clearcoat, 0.0f, 1.0f);
  b.cc_alpha = sqr(clamp(cc_roughness, 0.0f, 1.0f));
  b.thin = (m->flags & SL_MAT_THIN_WALLED) != 0;
  bsdf_set_ior(&b, m, m->ior);
  b.spec_weight = clamp(m->specular.w, 0.0f, 1.0f);
#ifndef SL_FEATURE_SPECULAR
  b.spec_weight = 1.0f;
#endif
#ifndef SL_FEATURE_METAL
  b.metallic = 0.0f;
#endif
#if SL_BSDF_EXTENDED
  b.alpha_y = b.alpha;
  b.sheen = (float3)(0.0f);
  b.sheen_alpha = 1.0f;
#endif
  *aniso_dir = (float2)(1.0f, 0.0f);
#ifdef SL_FEATURE_ANISOTROPY
  float strength = m->anisotropy.x;
  float2 dir = (float2)(1.0f, 0.0f);
#ifdef SL_FEATURE_TEXTURES
  if (SL_HAS_TEX(m, SL_TEX_ANISOTROPY)) {
    float4 t = texture_lookup(s, &m->tex[SL_TEX_ANISOTROPY], uv);
    float2 d = (float2)(t.x, t.y) * 2.0f - (float2)(1.0f);
    if (dot(d, d) > 1e-12f) dir = normalize(d);
    strength *= t.z;
  }
#endif
  strength = clamp(strength, 0.0f, 1.0f);
  *aniso_dir = (float2)(m->anisotropy.y * dir.x - m->anisotropy.z * dir.y, m->anisotropy.z * dir.x + m->anisotropy.y * dir.y);
  b.alpha = sl_anisotropic_alpha(b.alpha_y, strength);
  /* A smooth bitangent under a rough tangent is a ridge, not a delta: keep it finite. */
  b.alpha_y = fmax(b.alpha_y, SL_DELTA_ALPHA);
#endif
#ifdef SL_FEATURE_SHEEN
  float3 sheen = f4to3(m->sheen);
  float sheen_r = m->sheen.w;
#ifdef SL_FEATURE_TEXTURES
  if (SL_HAS_TEX(m, SL_TEX_SHEEN_COLOR)) sheen *= f4to3(texture_lookup(s, &m->tex[SL_TEX_SHEEN_COLOR], uv));
  if (SL_HAS_TEX(m, SL_TEX_SHEEN_ROUGHNESS)) sheen_r *= texture_lookup(s, &m->tex[SL_TEX_SHEEN_ROUGHNESS], uv).w;
#endif
  b.sheen = clamp(sheen, 0.0f, 1.0f);
  b.sheen_alpha = sqr(clamp(sheen_r, SL_SHEEN_MIN_ROUGHNESS, 1.0f));
#endif
  return b;
}

/* True when every lobe of b is a delta lobe (a mirror or smooth glass): light tracing
 * cannot connect such a vertex to anything. */
inline bool bsdf_all_delta(const BsdfParams* b) {
#ifdef SL_FEATURE_SHEEN
  if (max3(b->sheen) > 0.0f) return false;
#endif
  return sl_all_delta_lobes(b->alpha, b->metallic, b->transmission, b->clearcoat, b->cc_alpha);
}

#ifdef SL_FEATURE_ANISOTROPY
/* The shading frame whose tangent is the anisotropy direction dir (tangent-frame
 * coordinates): the TANGENT attribute (bitangent cross(n, t) w, as glTF defines it), or
 * without it the direction of increasing u on the triangle (bitangent: increasing v);
 * without uvs either, an arbitrary frame. */
inline Frame anisotropy_frame(const SceneData* s, const __global Triangle* tri, const __global TriangleInfo* info,
                              const Hit* h, float3 ns, float2 dir) {
  float3 t, bt;
  if (info->flags & SL_TRI_HAS_TANGENTS) {
    float b0 = 1.0f - h->b1 - h->b2;
    float4 t0 = s->verts[info->v[0]].tangent;
    t = f4to3(t0) * b0 + f4to3(s->verts[info->v[1]].tangent) * h->b1 + f4to3(s->verts[info->v[2]].tangent) * h->b2;
    bt = cross(ns, t) * (t0.w < 0.0f ? -1.0f : 1.0f);
  } else if (info->flags & SL_TRI_HAS_UV0) {
    float4 u0 = s->verts[info->v[0]].uv, u1 = s->verts[info->v[1]].uv, u2 = s->verts[info->v[2]].uv;
    float du1 = u1.x - u0.x, dv1 = u1.y - u0.y, du2 = u2.x - u0.x, dv2 = u2.y - u0.y;
    float det = du1 * dv2 - du2 * dv1;
    if (!(fabs(det) > 1e-20f)) return frame_from_normal(ns);
    float3 e1 = f4to3(tri->e1), e2 = f4to3(tri->e2);
    t = (e1 * dv2 - e2 * dv1) / det;
    float3 dpdv = (e2 * du1 - e1 * du2) / det;
    bt = cross(ns, t) * (dot(cross(ns, t), dpdv) < 0.0f ? -1.0f : 1.0f);
  } else {
    return frame_from_normal(ns);
  }
  /* Unit tangent and bitangent in the shading plane, so that dir's angle is kept. */
  t -= ns * dot(ns, t);
  float tl = length(t);
  if (!(tl > 1e-12f)) return frame_from_normal(ns);
  t /= tl;
  bt = cross(ns, t) * (dot(bt, cross(ns, t)) < 0.0f ? -1.0f : 1.0f);
  return frame_from_normal_tangent(ns, t * dir.x + bt * dir.y);
}
#endif

inline void surface_from_hit(const SceneData* s, const Hit* h, float3 d, SurfaceHit* sh) {
  const __global Triangle* tri = &s->tris[h->tri];
  const __global TriangleInfo* info = &s->tri_info[h->tri];
  const __global Material* m = &s->mats[info->material];
  float3 e1 = f4to3(tri->e1), e2 = f4to3(tri->e2);
  sh->p = f4to3(tri->v0) + e1 * h->b1 + e2 * h->b2;
  float3 ng = normalize(cross(e1, e2));
  float b0 = 1.0f - h->b1 - h->b2;
  float3 ns = ng;
  if (info->flags & SL_TRI_HAS_NORMALS) {
    float3 n = f4to3(s->verts[info->v[0]].normal) * b0 + f4to3(s->verts[info->v[1]].normal) * h->b1 +
               f4to3(s->verts[info->v[2]].normal) * h->b2;
    float len = length(n);
    if (len > 1e-8f) ns = n / len;
    if (dot(ns, ng) < 0.0f) ns = -ns;
  }
  sh->uv = (info->flags & (SL_TRI_HAS_UV0 | SL_TRI_HAS_UV1)) ? interpolate_uv(s, info, h->b1, h->b2) : (float4)(0.0f);
  sh->tri = h->tri;
  sh->material = info->material;
  float2 aniso_dir;
  sh->bsdf = material_bsdf(s, m, sh->uv, &aniso_dir);
  sh->front = dot(d, ng) < 0.0f;

#ifdef SL_FEATURE_NORMAL_MAPS
  if (SL_HAS_TEX(m, SL_TEX_NORMAL) && (info->flags & SL_TRI_HAS_TANGENTS)) {
    float4 t0 = s->verts[info->v[0]].tangent, t1 = s->verts[info->v[1]].tangent, t2 = s->verts[info->v[2]].tangent;
    float3 t = f4to3(t0) * b0 + f4to3(t1) * h->b1 + f4to3(t2) * h->b2;
    Frame tf = frame_from_normal_tangent(ns, t);
    float3 tn = f4to3(texture_lookup(s, &m->tex[SL_TEX_NORMAL], sh->uv)) * 2.0f - (float3)(1.0f);
    float sc = m->tex[SL_TEX_NORMAL].scale;
    tn = (float3)(tn.x * sc, tn.y * sc * (t0.w < 0.0f ? -1.0f : 1.0f), fmax(tn.z, 1e-3f));
    float3 mapped = normalize(to_world(&tf, tn));
    if (dot(mapped, ng) > 0.05f) ns = mapped;
  }
#endif

  /* Opaque surfaces face the incoming ray whichever side was hit; transmissive surfaces
   * keep the outward normal so the BSDF knows inside from outside. */
  bool transmissive = sh->bsdf.transmission > 0.0f;
  if (!transmissive && !sh->front) {
    ng = -ng;
    ns = -ns;
  }
  sh->ng = ng;
  sh->ns = ns;
  sh->frame = frame_from_normal(ns);
#ifdef SL_FEATURE_ANISOTROPY
  if (m->anisotropy.x > 0.0f) sh->frame = anisotropy_frame(s, tri, info, h, ns, aniso_dir);
#endif

  sh->emission = (float3)(0.0f);
  if (info->light >= 0 && (sh->front || (m->flags & SL_MAT_DOUBLE_SIDED))) sh->emission = material_emission(s, m, sh->uv);
}

/* Directions are consistent with the geometry when the shading frame and the geometric
 * normal agree on which side each lies; otherwise light would leak through surfaces. */
inline bool sides_consistent(const SurfaceHit* sh, float3 w_world, float w_local_z) {
  return (dot(w_world, sh->ng) > 0.0f) == (w_local_z > 0.0f);
}

/* Absorption coefficient of the medium a ray enters when it leaves sh along wi, given
 * the medium wo came through. Refraction into a volume material enters its medium;
 * refraction out of one returns to the outside (media are not nested). */
inline float3 medium_after(const SceneData* s, const SurfaceHit* sh, float3 wo, float3 wi, float3 current) {
#ifdef SL_FEATURE_VOLUME
  bool transmitted = (dot(wo, sh->ng) > 0.0f) != (dot(wi, sh->ng) > 0.0f);
  if (!transmitted) return current;
  const __global Material* m = &s->mats[sh->material];
  if (!(m->flags & SL_MAT_VOLUME)) return current;
  return dot(wi, sh->ng) < 0.0f ? f4to3(m->sigma_a) : (float3)(0.0f);
#else
  return current;
#endif
}

inline float3 medium_transmittance(float3 sigma, float dist) {
#ifdef SL_FEATURE_VOLUME
  if (is_black(sigma)) return (float3)(1.0f);
  return exp(-sigma * dist);
#else
  return (float3)(1.0f);
#endif
}

#endif
