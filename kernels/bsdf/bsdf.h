/* The glTF metallic-roughness BSDF, as one physically based model evaluated and sampled by
 * the same code for every method.
 *
 * Layers, top to bottom (all in the local shading frame, z = shading normal, the normal
 * facing the outside of the object):
 *   clearcoat   GGX reflection, F0 = 0.04, weight `clearcoat`;
 *   sheen       (KHR_materials_sheen) Charlie sheen under the coat (sheen.h);
 *   base        attenuated by the coat and the sheen: A = (1 - cc Fc(cos_o)) (1 - cc
 *               Fc(cos_i)) min(1 - S(cos_o), 1 - S(cos_i)), S the sheen's share, which
 *               keeps the model reciprocal; the GGX lobes below are anisotropic
 *               (KHR_materials_anisotropy: alpha along the frame's tangent, alpha_y
 *               along its bitangent);
 *     metal       weight metallic: GGX reflection with Schlick F0 = base colour;
 *     dielectric  weight 1 - metallic, split by transmission t:
 *       (1 - t)  GGX specular reflection with F = s (F0 + (1 - F0) (1 - cos)^5),
 *                F0 = min(((ior-1)/(ior+1))^2 specular_colour, 1), s = specularFactor,
 *                over a Lambertian base scaled by (1 - F(cos_o)) (1 - F(cos_i)), so the
 *                diffuse light is what the specular layer lets through, both ways;
 *       t        a dielectric interface (exact Fresnel, Walter et al. 2007 when rough)
 *                whose transmission is tinted by the base colour and crosses the coat
 *                once, (1 - cc Fc(cos of the outside one of wo, wi)); thin-walled
 *                materials transmit without bending (the mirrored reflection direction).
 * A lobe with alpha = roughness^2 below SL_DELTA_ALPHA is a delta lobe: sampled, never
 * evaluated. bsdf_eval and bsdf_pdf cover the non-delta lobes only; bsdf_sample picks one
 * lobe by an approximate albedo and, for a non-delta lobe, returns the value and pdf of
 * all non-delta lobes together (one-sample MIS over lobes).
 *
 * Seen from inside a transmissive object (wo.z < 0; for a thin wall, from its back) only
 * the interface exists, and only the part w = (1 - metallic) t of the surface transmits.
 * With F the Fresnel reflectance of the microfacet and C the coat transmittance above,
 *   outside -> inside  w (1 - F) C       inside -> outside  w (1 - F) C
 *   outside -> outside w F A (+ the other lobes)
 *   inside  -> inside  R = F + (1 - w)(1 - F) = 1 - w (1 - F)
 * The transmission carries the same weight both ways, so with (1 - F) symmetric under
 * refraction f is reciprocal: f_radiance(wo, wi) = f_importance(wi, wo), and the reverse
 * pdf bsdf_pdf(wi, wo) is positive wherever f is, as light tracing and bidirectional
 * methods need. Inside, whatever does not leave is reflected (the opaque part of the
 * surface acts as a mirror from behind), so no energy is lost inside; pure glass (w = 1)
 * is the plain interface. bsdf_sample from inside reflects with probability R and
 * transmits with w (1 - F), so its weights are those of pure glass.
 * `radiance` selects the adjoint: 1 when wo points to the camera (radiance flows along
 * wi -> wo; refraction scales by 1/eta^2), 0 when wo points to a light (importance). */
#ifndef SL_BSDF_H
#define SL_BSDF_H

#include "bsdf/fresnel.h"
#include "bsdf/microfacet.h"
#include "bsdf/sheen.h"

#define SL_LOBE_CLEARCOAT 0
#define SL_LOBE_METAL 1
#define SL_LOBE_SPECULAR 2
#define SL_LOBE_DIFFUSE 3
#define SL_LOBE_GLASS 4
#define SL_LOBE_SHEEN 5
#ifdef SL_FEATURE_SHEEN
#define SL_NUM_LOBES 6
#else
#define SL_NUM_LOBES 5
#endif

/* Programs for scenes with anisotropy or sheen carry their parameters; the others keep
 * the smaller record (and the registers and wavefront slots it costs). */
#if defined(SL_FEATURE_ANISOTROPY) || defined(SL_FEATURE_SHEEN)
#define SL_BSDF_EXTENDED 1
#else
#define SL_BSDF_EXTENDED 0
#endif

typedef struct {
  float3 base;
  float3 spec_f0;      /* dielectric specular F0 (already times specular colour) */
#if SL_BSDF_EXTENDED
  float3 sheen;        /* KHR_materials_sheen colour (0: no sheen) */
  float alpha_y;       /* GGX alpha of base lobes along the frame's bitangent (anisotropy) */
  float sheen_alpha;   /* Charlie sheen roughness^2 */
#endif
  float spec_weight;   /* specularFactor */
  float metallic;
  float alpha;         /* GGX alpha of base lobes (with anisotropy: along the frame's tangent, the larger) */
  float ior;
  float transmission;
  float clearcoat;
  float cc_alpha;
  int thin;            /* thin-walled transmission */
} BsdfParams;

typedef struct {
  float3 wi;
  float3 weight; /* f |cos_i| / pdf */
  float pdf;     /* solid-angle pdf (for a delta lobe: the discrete lobe probability) */
  int delta;
  int lobe;
} BsdfSample;

/* The GGX alphas of the base lobes (metal, specular, glass): alpha >= alpha_y, so a lobe
 * is a delta lobe when alpha is below SL_DELTA_ALPHA. */
inline float2 base_alphas(const BsdfParams* b) {
#ifdef SL_FEATURE_ANISOTROPY
  return (float2)(b->alpha, b->alpha_y);
#else
  return (float2)(b->alpha);
#endif
}
inline float2 coat_alphas(const BsdfParams* b) { return (float2)(b->cc_alpha); }

inline bool bsdf_is_delta_lobe(const BsdfParams* b, int lobe) {
  return lobe == SL_LOBE_CLEARCOAT ? b->cc_alpha < SL_DELTA_ALPHA
                                   : (lobe != SL_LOBE_DIFFUSE && lobe != SL_LOBE_SHEEN && b->alpha < SL_DELTA_ALPHA);
}

inline float spec_fresnel(const BsdfParams* b, float c) {
  return b->spec_weight * fresnel_schlick(max3(b->spec_f0), c);
}
inline float3 spec_fresnel3(const BsdfParams* b, float c) {
  return b->spec_weight * fresnel_schlick3(b->spec_f0, c);
}
inline float coat_fresnel(const BsdfParams* b, float c) { return b->clearcoat * fresnel_schlick(0.04f, c); }

/* The sheen's share of light at |cos| c (max(colour) E(c), at most 1) and what it lets
 * through to the lobes below it, 1 - that (sheen.h). 0 and 1 without KHR_materials_sheen. */
inline float sheen_share(const BsdfParams* b, float c) {
#ifdef SL_FEATURE_SHEEN
  return fmin(1.0f, max3(b->sheen) * sheen_albedo(c, b->sheen_alpha));
#else
  return 0.0f;
#endif
}
inline float sheen_scaling(const BsdfParams* b, float3 wo, float3 wi) {
  return fmin(1.0f - sheen_share(b, fabs(wo.z)), 1.0f - sheen_share(b, fabs(wi.z)));
}

#ifdef SL_LAMBERTIAN_ONLY
/* Every material of the scene is Lambertian (src/scene/scene_common.cpp,
 * EveryMaterialLambertian): no metal, glass, coat or sheen, and specularFactor 0, so the
 * model is base / pi, sampled by the cosine. This and the bsdf_eval, bsdf_pdf and
 * bsdf_sample at the end give what the general ones give for such a material
 * (tests/unit/test_bsdf.cpp) without their loops over lobes. */
inline bool bsdf_lobe_probs(const BsdfParams* b, float3 wo, float* p) {
  for (int i = 0; i < SL_NUM_LOBES; ++i) p[i] = 0.0f;
  p[SL_LOBE_DIFFUSE] = 1.0f;
  return wo.z >= 0.0f;
}
#else
/* Lobe selection probabilities for wo (local). Returns false when nothing scatters. */
inline bool bsdf_lobe_probs(const BsdfParams* b, float3 wo, float* p) {
  for (int i = 0; i < SL_NUM_LOBES; ++i) p[i] = 0.0f;
  if (wo.z < 0.0f) {
    if (b->transmission <= 0.0f) return false;
    p[SL_LOBE_GLASS] = 1.0f;
    return true;
  }
  float c = fmax(wo.z, 0.0f);
  float pc = coat_fresnel(b, c);
  float ps = sheen_share(b, c);
  float a = (1.0f - pc) * (1.0f - ps);
  float diel = (1.0f - b->metallic);
  p[SL_LOBE_CLEARCOAT] = pc;
#ifdef SL_FEATURE_SHEEN
  p[SL_LOBE_SHEEN] = (1.0f - pc) * ps;
#endif
  p[SL_LOBE_METAL] = a * b->metallic * fmax(luminance(fresnel_schlick3(b->base, c)), 0.02f);
  float fs = spec_fresnel(b, c);
  p[SL_LOBE_SPECULAR] = a * diel * (1.0f - b->transmission) * fs;
  p[SL_LOBE_DIFFUSE] = a * diel * (1.0f - b->transmission) * fmax(luminance(b->base), 0.02f) * (1.0f - fs);
  p[SL_LOBE_GLASS] = a * diel * b->transmission;
  float sum = 0.0f;
  for (int i = 0; i < SL_NUM_LOBES; ++i) sum += p[i];
  if (!(sum > 0.0f)) return false;
  for (int i = 0; i < SL_NUM_LOBES; ++i) p[i] /= sum;
  return true;
}
#endif /* SL_LAMBERTIAN_ONLY */

/* Coat attenuation of the layers under it (sheen and base) for a pair of directions. */
inline float coat_attenuation(const BsdfParams* b, float3 wo, float3 wi) {
  return (1.0f - coat_fresnel(b, fabs(wo.z))) * (1.0f - coat_fresnel(b, fabs(wi.z)));
}
/* What reaches the base lobes through the coat and the sheen, for a pair of directions
 * (reflection: both cross both layers) and for one crossing at |cos| c (transmission). */
inline float base_attenuation(const BsdfParams* b, float3 wo, float3 wi) {
  return coat_attenuation(b, wo, wi) * sheen_scaling(b, wo, wi);
}
inline float base_crossing(const BsdfParams* b, float c) {
  return (1.0f - coat_fresnel(b, c)) * (1.0f - sheen_share(b, c));
}

/* The part of the surface that transmits: the weight of the glass lobe. */
inline float glass_weight(const BsdfParams* b) { return (1.0f - b->metallic) * b->transmission; }

/* What a thin-walled wall whose glass lobe is a delta lobe lets straight through along wo
 * (local, from either side): the value of bsdf_sample's straight-through sample times its
 * probability, base (1 - Fc) w (1 - F) at |cos| of wo, or 0 for any other surface. Shadow
 * rays of the path tracer cross such walls with it (integrators/shadow_query.h). */
inline float3 bsdf_thin_pass(const BsdfParams* b, float3 wo) {
  float w = glass_weight(b);
  if (!b->thin || !bsdf_is_delta_lobe(b, SL_LOBE_GLASS) || !(w > 0.0f)) return (float3)(0.0f);
  float c = fabs(wo.z);
  return b->base * (base_crossing(b, c) * w * (1.0f - fresnel_dielectric(c, b->ior)));
}

/* Reflection R and transmission T of the interface for a microfacet Fresnel F, as
 * probabilities of the sampler and factors of f: F and 1 - F from outside (co > 0; the
 * glass lobe's weight w comes on top), from inside R = F + (1 - w)(1 - F), T = w (1 - F)
 * (the only lobe there). See the top of this file. */
inline void glass_split(const BsdfParams* b, float F, float co, float* R, float* T) {
  float w = co < 0.0f ? glass_weight(b) : 1.0f;
  *R = F + (1.0f - w) * (1.0f - F);
  *T = w * (1.0f - F);
}

/* The coat and sheen over the glass lobe: crossed once, along the outside direction, by
 * transmission; twice by reflection outside; not at all by reflection inside. */
inline float glass_coat(const BsdfParams* b, float3 wo, float3 wi) {
  if (wo.z * wi.z < 0.0f) return base_crossing(b, wo.z > 0.0f ? wo.z : wi.z);
  return wo.z > 0.0f ? base_attenuation(b, wo, wi) : 1.0f;
}

/* Rough GGX reflection with a scalar/colour Fresnel computed by the caller from wo.h;
 * returns D G / (4 cos_o cos_i) and the visible-normal pdf of wi. */
inline float ggx_reflection(float3 wo, float3 wi, float2 alpha, float* pdf, float* cos_oh) {
  *pdf = 0.0f;
  if (wo.z <= 0.0f || wi.z <= 0.0f) return 0.0f;
  float3 h = wo + wi;
  float hl = length(h);
  if (!(hl > 0.0f)) return 0.0f;
  h /= hl;
  float oh = dot(wo, h);
  if (oh <= 0.0f) return 0.0f;
  *cos_oh = oh;
  *pdf = ggx_pdf_visible(wo, h, alpha) / (4.0f * oh);
  return ggx_d(h, alpha) * ggx_g(wo, wi, alpha) / (4.0f * wo.z * wi.z);
}

/* Rough dielectric interface (reflection and refraction), either side. Returns f and the
 * pdf of choosing this wi (including the reflect/refract choice by Fresnel). */
inline float glass_rough(const BsdfParams* b, float3 wo, float3 wi, int radiance, float* pdf) {
  *pdf = 0.0f;
  float co = wo.z, ci = wi.z;
  if (co == 0.0f || ci == 0.0f) return 0.0f;
  if (b->thin) {
    /* Thin wall: the transmitted direction is the reflection mirrored through the plane. */
    float3 wr = co * ci > 0.0f ? wi : (float3)(wi.x, wi.y, -wi.z);
    float3 wo_u = co > 0.0f ? wo : -wo;
    float3 wr_u = co > 0.0f ? wr : -wr;
    float p, oh = 1.0f;
    float f = ggx_reflection(wo_u, wr_u, base_alphas(b), &p, &oh);
    float R, T;
    glass_split(b, fresnel_dielectric(oh, b->ior), co, &R, &T);
    float w = co * ci > 0.0f ? R : T;
    *pdf = p * w;
    return f * w;
  }
  bool reflect = co * ci > 0.0f;
  float etap = 1.0f;
  if (!reflect) etap = co > 0.0f ? b->ior : 1.0f / b->ior;
  float3 h = wi * etap + wo;
  float hl = length(h);
  if (!(hl > 0.0f)) return 0.0f;
  h /= hl;
  if (h.z < 0.0f) h = -h;
  float oh = dot(wo, h), ih = dot(wi, h);
  if (ih * ci < 0.0f || oh * co < 0.0f) return 0.0f;
  float R, T;
  glass_split(b, fresnel_dielectric(oh, b->ior), co, &R, &T);
  float2 al = base_alphas(b);
  float D = ggx_d(h, al), G = ggx_g(wo, wi, al);
  float pv = ggx_pdf_visible(wo, h, al);
  if (reflect) {
    *pdf = pv / (4.0f * fabs(oh)) * R;
    return D * G * R / fabs(4.0f * ci * co);
  }
  float denom = sqr(ih + oh / etap);
  if (!(denom > 0.0f)) return 0.0f;
  *pdf = pv * fabs(ih) / denom * T;
  float ft = D * T * G * fabs(ih * oh / (denom * ci * co));
  if (radiance) ft /= sqr(etap);
  return ft;
}

/* f and pdf of one non-delta lobe. */
inline float3 bsdf_lobe_eval(const BsdfParams* b, int lobe, float3 wo, float3 wi, int radiance, float* pdf) {
  *pdf = 0.0f;
  float oh = 1.0f;
  if (lobe == SL_LOBE_GLASS) {
    float f = glass_rough(b, wo, wi, radiance, pdf);
    float a = glass_coat(b, wo, wi);
    float3 tint = wo.z * wi.z < 0.0f ? b->base : (float3)(1.0f);
    float w = wo.z > 0.0f ? glass_weight(b) : 1.0f; /* from inside, in glass_split */
    return tint * (f * a * w);
  }
  if (wo.z <= 0.0f || wi.z <= 0.0f) return (float3)(0.0f);
  if (lobe == SL_LOBE_CLEARCOAT) {
    float f = ggx_reflection(wo, wi, coat_alphas(b), pdf, &oh);
    return (float3)(f * coat_fresnel(b, oh));
  }
#ifdef SL_FEATURE_SHEEN
  if (lobe == SL_LOBE_SHEEN) {
    /* Renormalised where the lobe would reflect more than it receives (sheen.h). */
    float e = fmax(1.0f, fmax(sheen_albedo(wo.z, b->sheen_alpha), sheen_albedo(wi.z, b->sheen_alpha)));
    *pdf = wi.z * SL_INV_PI;
    return b->sheen * (sheen_brdf(wo, wi, b->sheen_alpha) * coat_attenuation(b, wo, wi) / e);
  }
#endif
  float a = base_attenuation(b, wo, wi);
  if (lobe == SL_LOBE_METAL) {
    float f = ggx_reflection(wo, wi, base_alphas(b), pdf, &oh);
    return fresnel_schlick3(b->base, oh) * (f * a * b->metallic);
  }
  float w = a * (1.0f - b->metallic) * (1.0f - b->transmission);
  if (lobe == SL_LOBE_SPECULAR) {
    float f = ggx_reflection(wo, wi, base_alphas(b), pdf, &oh);
    return spec_fresnel3(b, oh) * (f * w);
  }
  /* diffuse */
  *pdf = wi.z * SL_INV_PI;
  float t = (1.0f - spec_fresnel(b, wo.z)) * (1.0f - spec_fresnel(b, wi.z));
  return b->base * (SL_INV_PI * w * t);
}

#ifdef SL_LAMBERTIAN_ONLY
inline float3 bsdf_eval(const BsdfParams* b, float3 wo, float3 wi, int radiance, float* pdf_out) {
  *pdf_out = 0.0f;
  if (wo.z <= 0.0f || wi.z <= 0.0f || is_black(b->base)) return (float3)(0.0f);
  *pdf_out = wi.z * SL_INV_PI;
  return b->base * SL_INV_PI;
}

inline float bsdf_pdf(const BsdfParams* b, float3 wo, float3 wi) {
  return wo.z > 0.0f && wi.z > 0.0f && !is_black(b->base) ? wi.z * SL_INV_PI : 0.0f;
}

inline bool bsdf_sample(const BsdfParams* b, float3 wo, float u_lobe, float2 u_dir, int radiance, BsdfSample* out) {
  if (wo.z <= 0.0f || is_black(b->base)) return false;
  float3 wi = cosine_hemisphere(u_dir);
  if (wi.z <= 0.0f) return false;
  out->lobe = SL_LOBE_DIFFUSE;
  out->delta = 0;
  out->wi = wi;
  out->pdf = wi.z * SL_INV_PI;
  out->weight = b->base; /* f cos / pdf */
  return true;
}
#else
/* Sum over non-delta lobes: f(wo, wi) and the pdf that bsdf_sample picks wi. */
inline float3 bsdf_eval(const BsdfParams* b, float3 wo, float3 wi, int radiance, float* pdf_out) {
  float p[SL_NUM_LOBES];
  float3 f = (float3)(0.0f);
  float pdf = 0.0f;
  if (bsdf_lobe_probs(b, wo, p)) {
    for (int l = 0; l < SL_NUM_LOBES; ++l) {
      if (p[l] <= 0.0f || bsdf_is_delta_lobe(b, l)) continue;
      float lp;
      f += bsdf_lobe_eval(b, l, wo, wi, radiance, &lp);
      pdf += p[l] * lp;
    }
  }
  /* Where nothing scatters bsdf_sample fails, so the density of its samples is 0 there
   * (a sheen that takes all the light at grazing angles and returns none of it). */
  *pdf_out = is_black(f) ? 0.0f : pdf;
  return f;
}

inline float bsdf_pdf(const BsdfParams* b, float3 wo, float3 wi) {
  float pdf;
  bsdf_eval(b, wo, wi, 1, &pdf);
  return pdf;
}

/* Samples wi for wo. u_lobe picks the lobe (and, rescaled, reflect/refract on smooth
 * glass); u_dir the direction. */
inline bool bsdf_sample(const BsdfParams* b, float3 wo, float u_lobe, float2 u_dir, int radiance, BsdfSample* out) {
  float p[SL_NUM_LOBES];
  if (!bsdf_lobe_probs(b, wo, p)) return false;
  int lobe = SL_NUM_LOBES - 1;
  float cdf = 0.0f;
  for (int l = 0; l < SL_NUM_LOBES; ++l) {
    if (u_lobe < cdf + p[l]) {
      lobe = l;
      break;
    }
    cdf += p[l];
  }
  while (lobe > 0 && p[lobe] <= 0.0f) --lobe;
  float u_re = clamp((u_lobe - cdf) / p[lobe], 0.0f, 0.99999994f);
  out->lobe = lobe;

  if (bsdf_is_delta_lobe(b, lobe)) {
    out->delta = 1;
    float3 wi;
    float3 f_cos;
    if (lobe == SL_LOBE_GLASS) {
      float F = b->thin ? fresnel_dielectric(fabs(wo.z), b->ior) : fresnel_dielectric(wo.z, b->ior);
      float R, T;
      glass_split(b, F, wo.z, &R, &T);
      float3 tint = (float3)(1.0f);
      float w;
      if (u_re < R) {
        wi = (float3)(-wo.x, -wo.y, wo.z);
        w = 1.0f;  /* R / R */
        out->pdf = p[lobe] * R;
      } else {
        if (b->thin) {
          wi = -wo;
        } else {
          float etap;
          if (!refract_dir(wo, (float3)(0.0f, 0.0f, 1.0f), b->ior, &etap, &wi)) return false;
          tint = radiance ? (float3)(1.0f / sqr(etap)) : (float3)(1.0f);
        }
        tint *= b->base;
        w = 1.0f;  /* T / T */
        out->pdf = p[lobe] * T;
      }
      float a = glass_coat(b, wo, wi);
      float lw = wo.z > 0.0f ? glass_weight(b) : 1.0f;
      f_cos = tint * (w * a * lw);
    } else {
      if (wo.z <= 0.0f) return false;
      wi = (float3)(-wo.x, -wo.y, wo.z);
      out->pdf = p[lobe];
      if (lobe == SL_LOBE_CLEARCOAT) {
        f_cos = (float3)(coat_fresnel(b, wo.z));
      } else {
        float a = base_attenuation(b, wo, wi);
        f_cos = lobe == SL_LOBE_METAL ? fresnel_schlick3(b->base, wo.z) * (a * b->metallic)
                                      : spec_fresnel3(b, wo.z) * (a * (1.0f - b->metallic) * (1.0f - b->transmission));
      }
    }
    out->wi = wi;
    out->weight = f_cos / p[lobe];
    return out->pdf > 0.0f && !is_black(out->weight);
  }

  out->delta = 0;
  float3 wi;
  if (lobe == SL_LOBE_DIFFUSE || lobe == SL_LOBE_SHEEN) {
    wi = cosine_hemisphere(u_dir);
  } else {
    float2 alpha = lobe == SL_LOBE_CLEARCOAT ? coat_alphas(b) : base_alphas(b);
    float3 h = ggx_sample_visible(wo, alpha, u_dir);
    if (lobe == SL_LOBE_GLASS) {
      /* A thin wall is entered from air on either side (as in glass_rough and the smooth
       * case above): no inside Fresnel, no total internal reflection. */
      float oh = dot(wo, h);
      float R, T;
      glass_split(b, fresnel_dielectric(b->thin ? fabs(oh) : oh, b->ior), wo.z, &R, &T);
      if (u_re < R) {
        wi = reflect_dir(wo, h);
        if (wi.z * wo.z <= 0.0f) return false;
      } else if (b->thin) {
        wi = reflect_dir(wo, h);
        wi.z = -wi.z;
        if (wi.z * wo.z >= 0.0f) return false;
      } else {
        float etap;
        if (!refract_dir(wo, h, b->ior, &etap, &wi)) return false;
        if (wi.z * wo.z >= 0.0f) return false;
      }
    } else {
      wi = reflect_dir(wo, h);
      if (wi.z <= 0.0f) return false;
    }
  }
  float pdf;
  float3 f = bsdf_eval(b, wo, wi, radiance, &pdf);
  if (!(pdf > 0.0f)) return false;
  out->wi = wi;
  out->pdf = pdf;
  out->weight = f * (fabs(wi.z) / pdf);
  return !is_black(out->weight) && is_valid_radiance(out->weight);
}
#endif /* SL_LAMBERTIAN_ONLY */

#endif
