/* Camera sub-paths: the path tracer (next-event estimation combined with BSDF sampling by
 * the power heuristic, unbiased Russian roulette) and, with `light_strategy`, IBPT's two
 * camera strategies, whose MIS weights then also count the light strategy (mis.h).
 * Every contribution is tagged when it is made: direct (an emitter seen directly, or
 * camera -> surface -> light) or indirect.
 *
 * Depth follows pbrt-v4's maxdepth: the emitter at loop index k (vertex x(k+1)) was
 * reached after k scattering events; a vertex scatters only while k < max_depth. */
#ifndef SL_CAMERA_PATH_H
#define SL_CAMERA_PATH_H

#include "integrators/dispersion.h"
#include "integrators/mis.h"
#include "integrators/path_select.h"
#include "integrators/path_step.h"
#include "integrators/roulette.h"
#include "integrators/shadow_query.h"
#include "lights/emission.h"

typedef struct {
  float3 direct;
  float3 indirect;
} SplitRadiance;

inline void add_split(SplitRadiance* r, float3 c, bool direct) {
  if (!is_valid_radiance(c)) return; /* dropped whole: never a NaN or Inf in the film */
  if (direct) r->direct += c;
  else r->indirect += c;
}

/* The film position of a sample of pixel (px, py): the pixel's corner plus the camera
 * stream's pixel dimensions (a box filter of one pixel). */
inline float2 pixel_sample_position(SampleSource* ss, int px, int py) {
  return (float2)((float)px, (float)py) + sample_2d(ss, SL_STREAM_CAMERA, SL_DIM_PIXEL);
}

/* The state a camera path carries from one vertex to the next: the next ray, the
 * throughput, the medium, and the MIS state of mis.h. The loop of camera_path_trace is cut
 * into the steps below at the points where a wavefront renderer (kernels/wavefront/)
 * stores this state to memory between kernels; the megakernel runs the same steps back
 * to back, so both compute one estimator from one code.
 *
 * fwd_w: solid-angle pdf of the direction from x(j-1) to x(j) (the camera's for j = 1,
 * pseudo 1 after a delta lobe); mis_a: the running ratio a. Under the light strategy
 * every factor is evaluated between vertex positions, as the light side evaluates it,
 * not along the rays (which start off the surface): so x(j-1)'s BSDF, frame and direction
 * back to x(j-2) are kept, with |cos| at x(j-2) and the squared length of that segment.
 * The fields after fwd_w are read only under the light strategy (IBPT, MMLT). */
typedef struct {
  float3 o, d; /* the ray to x(k+1) */
  float3 beta;
  float3 sigma; /* absorption of the medium the ray travels through */
  float eta_scale;
  int k;          /* loop index: scattering events so far */
  int prev_delta; /* x(k) is the camera or scattered by a delta lobe: no explicit strategy */
  int dispersed;  /* beta carries its wavelength's weight (integrators/dispersion.h) */
  float3 prev_p;
  float fwd_w;
  float3 prev_ng;
  float mis_a, cos_prev, dist2;
  MisScatterVertex prev; /* x(k)'s BSDF, frame and direction back (mis.h) */
#ifdef SL_MIS_PROBE
  float4 pv[SL_PROBE_VERTS + 2];
#endif
} CameraPath;

#ifdef SL_MIS_PROBE
#define SL_PV_SET(i, v) if ((i) < SL_PROBE_VERTS) p->pv[i] = (v)
#endif

SL_PATH_STEP void camera_path_start(const SceneData* s, float2 film, CameraPath* p) {
  p->o = f4to3(s->cam->position);
  p->d = camera_direction(s->cam, film.x, film.y);
  p->beta = (float3)(1.0f);
  p->sigma = (float3)(0.0f);
  p->eta_scale = 1.0f;
  p->k = 0;
  p->prev_delta = 1;
  p->dispersed = 0;
  p->prev_p = p->o;
  p->prev_ng = (float3)(0.0f);
  p->fwd_w = camera_pdf_dir(s->cam, dot(p->d, f4to3(s->cam->forward)));
  p->mis_a = 1.0f;
  p->cos_prev = 1.0f;
  p->dist2 = 1.0f;
  p->prev.wo = (float3)(0.0f);
}

/* The ray p->o + t p->d met nothing: the environment's light, if any. */
SL_PATH_STEP void camera_path_escaped(const SceneData* s, const CameraPath* p, const int light_strategy, PathSelect sel,
                                SplitRadiance* r) {
#ifdef SL_FEATURE_ENVIRONMENT
  const int k = p->k;
  const float3 d = p->d;
  if (s->g->env_light >= 0 && path_select_takes(sel, k + 1, SL_STRATEGY_IMPLICIT)) {
    const __global Light* el = &s->lights[s->g->env_light];
    float pl = light_pdf_vertex(s, el, d);
    float rE = p->prev_delta ? 0.0f : pl / p->fwd_w;
    float rL = 0.0f;
    if (light_strategy && k > 0) {
      /* x(j) is at infinity along d: its c is fwd_w itself (solid angle). */
      float rev = k == 1 ? 1.0f : pdf_area(mis_pdf_between(&p->prev.bsdf, &p->prev.frame, p->prev_delta, d, p->prev.wo),
                                           p->cos_prev, p->dist2);
      rL = pl * light_emit_density(s, el, (float3)(0.0f), -d, 1.0f, fabs(dot(p->prev_ng, d))) * p->mis_a * rev / p->fwd_w;
    }
    add_split(r, p->beta * env_radiance(s, d) * mis_weight(rE, rL), k <= 1);
  }
#endif
}

/* The ray hit h: the surface there (sh), the MIS state brought to this vertex, and the
 * emitter seen there (the implicit strategy) added to r. True when the path scatters at
 * this vertex; then *wo (towards the previous vertex, between positions, as the light
 * side sees this vertex) and its local form *wo_l are set. */
SL_PATH_STEP bool camera_path_arrive(const SceneData* s, CameraPath* p, const Hit* h, SurfaceHit* sh, float3* wo_out,
                               float3* wo_l_out, const int light_strategy, PathSelect sel,
                               SplitRadiance* r SL_PROBE_ARG) {
  const int k = p->k;
  p->beta *= medium_transmittance(p->sigma, h->t);
  surface_from_hit(s, h, p->d, sh);
  float3 seg = sh->p - p->prev_p;
  float seg_len2 = dot(seg, seg);
  /* The direction from x(j-1) to x(j) between the positions (the camera ray starts at
   * the camera itself: there it is d). */
  float3 wseg = k == 0 ? p->d : seg * rsqrt(seg_len2);
  float fwd_area;
  if (light_strategy && k > 0) {
    /* r_(j-2): the light side samples x(j-2) from x(j-1), coming from x(j). */
    float rev = k == 1 ? 1.0f : pdf_area(mis_pdf_between(&p->prev.bsdf, &p->prev.frame, p->prev_delta, wseg, p->prev.wo),
                                         p->cos_prev, p->dist2);
    p->fwd_w = mis_pdf_between(&p->prev.bsdf, &p->prev.frame, p->prev_delta, p->prev.wo, wseg);
    p->cos_prev = fabs(dot(p->prev_ng, wseg)); /* now at x(j-1), towards x(j) */
    p->dist2 = seg_len2;
    fwd_area = pdf_area(p->fwd_w, fabs(dot(sh->ng, wseg)), p->dist2); /* c_j */
    p->mis_a *= rev / fwd_area;
  } else {
    p->cos_prev = fabs(dot(p->prev_ng, wseg));
    p->dist2 = seg_len2;
    fwd_area = pdf_area(p->fwd_w, fabs(dot(sh->ng, wseg)), p->dist2);
    if (light_strategy) p->mis_a /= fwd_area;
  }

  if (!is_black(sh->emission) && path_select_takes(sel, k + 1, SL_STRATEGY_IMPLICIT)) {
    int li = s->tri_info[h->tri].light;
    const __global Light* l = &s->lights[li];
    float pl = light_pdf_vertex(s, l, p->d);
    float rE = p->prev_delta ? 0.0f : pl / fwd_area;
    float rL = 0.0f;
    if (light_strategy) {
      float3 n_out = dot(sh->ng, p->d) < 0.0f ? sh->ng : -sh->ng; /* the face that emits towards x(j-1) */
      float e = k == 0 ? 1.0f : light_emit_density(s, l, n_out, -wseg, p->dist2, p->cos_prev);
      rL = pl * e * p->mis_a;
    }
    float w = mis_weight(rE, rL);
    add_split(r, p->beta * sh->emission * w, k <= 1);
#ifdef SL_MIS_PROBE
    SL_PV_SET(k, mis_probe_vertex(h->tri, h->b1, h->b2, false));
    mis_probe_event(probe, SL_STRATEGY_IMPLICIT, k + 1, w, li, p->pv, false);
#endif
  }
  if (k >= s->g->max_depth || (sel.length && k + 1 >= sel.length)) return false;

  float3 wo = -wseg;
  float3 wo_l = to_local(&sh->frame, wo);
  /* The light side makes the same check where it leaves a vertex towards the camera. */
  if (!sides_consistent(sh, wo, wo_l.z)) return false;
  *wo_out = wo;
  *wo_l_out = wo_l;
  return true;
}

/* The path scatters at sh (camera_path_arrive said so): a dispersive material there takes
 * the sample's wavelength before its BSDF is used (integrators/dispersion.h). */
SL_PATH_STEP void camera_path_disperse(const SceneData* s, SampleSource* ss, CameraPath* p, SurfaceHit* sh) {
  p->beta *= path_disperse(s, ss, sh, &p->dispersed);
}

/* Next-event estimation at the vertex sh (the explicit strategy): true when it makes a
 * contribution, pending its shadow ray (shadow_query.h). */
SL_PATH_STEP bool camera_path_nee(const SceneData* s, SampleSource* ss, const CameraPath* p, const SurfaceHit* sh,
                            float3 wo, float3 wo_l, const int light_strategy, PathSelect sel, ShadowQuery* q) {
  const int k = p->k;
  if (!(s->g->num_lights > 0 && path_select_takes(sel, k + 2, SL_STRATEGY_EXPLICIT))) return false;
  int li = light_select(s, sample_1d(ss, SL_STREAM_CONNECT, connect_dim(k, SL_DIM_NEE_SELECT)));
  LightSample ls;
  if (!light_sample_li(s, li, sh->p, sample_2d(ss, SL_STREAM_CONNECT, connect_dim(k, SL_DIM_NEE_POS)), &ls)) return false;
  float3 wi_l = to_local(&sh->frame, ls.wi);
  if (!sides_consistent(sh, ls.wi, wi_l.z)) return false;
  float pdf_b;
  float3 f = bsdf_eval(&sh->bsdf, wo_l, wi_l, 1, &pdf_b);
  if (is_black(f)) return false;
  /* Ratios in solid angle at x(j): the cosine at the light cancels. */
  float rI = ls.delta ? 0.0f : pdf_b / ls.pdf;
  float rL = 0.0f;
  if (light_strategy) {
    const __global Light* l = &s->lights[li];
    float d2 = ls.dist < SL_INF ? sqr(ls.dist) : 1.0f;
    float e = light_emit_density(s, l, ls.n, -ls.wi, d2, fabs(dot(sh->ng, ls.wi)));
    /* r_(j-1): the light side samples x(j-1) from x(j), coming from the light. */
    float rev = k == 0 ? 1.0f : pdf_area(bsdf_pdf(&sh->bsdf, wi_l, wo_l), p->cos_prev, p->dist2);
    rL = e * rev * p->mis_a;
  }
  float w = mis_weight(rI, rL);
  float3 tr = ls.dist < SL_INF ? medium_transmittance(medium_after(s, sh, wo, ls.wi, p->sigma), ls.dist)
                               : (float3)(1.0f);
  q->c = p->beta * f * (fabs(wi_l.z) * w / ls.pdf) * ls.li * tr;
  q->p = sh->p;
  q->ng = sh->ng;
  q->finite = ls.dist < SL_INF;
  q->q = q->finite ? ls.p : ls.wi;
  q->direct = k == 0;
  q->pixel = -1;
  q->passes = 0;
#ifdef SL_FEATURE_THIN_SHADES
  /* As many walls as the BSDF-sampled path could pass before max_depth (shadow_query.h). */
  if (!light_strategy && !sel.length) q->passes = s->g->max_depth - 1 - k;
#endif
#ifdef SL_MIS_PROBE
  q->light = li;
  q->b = ls.b;
  q->w = w;
#endif
  return true;
}

/* Continues the path from the vertex sh by sampling the BSDF, with Russian roulette: true
 * when it goes on (p then holds the next ray, p->k the next vertex's index). */
SL_PATH_STEP bool camera_path_scatter(const SceneData* s, SampleSource* ss, CameraPath* p, const Hit* h,
                                const SurfaceHit* sh, float3 wo, float3 wo_l, const int light_strategy,
                                PathSelect sel) {
  const int k = p->k;
  if (sel.length && sel.strategy == SL_STRATEGY_EXPLICIT && k + 2 >= sel.length) return false;
  BsdfSample bs;
  float u_lobe = sample_1d(ss, SL_STREAM_CAMERA, camera_dim(k, SL_DIM_LOBE));
  float2 u_dir = sample_2d(ss, SL_STREAM_CAMERA, camera_dim(k, SL_DIM_DIRECTION));
  if (!bsdf_sample(&sh->bsdf, wo_l, u_lobe, u_dir, 1, &bs)) return false;
  float3 wi = to_world(&sh->frame, bs.wi);
  if (!sides_consistent(sh, wi, bs.wi.z)) return false;
  p->beta *= bs.weight;
  if (bs.wi.z * wo_l.z < 0.0f && !sh->bsdf.thin && bs.lobe == SL_LOBE_GLASS) {
    /* Refraction scaled beta by 1/eta^2; roulette looks at beta without it. */
    float etap = wo_l.z > 0.0f ? sh->bsdf.ior : 1.0f / sh->bsdf.ior;
    p->eta_scale *= sqr(etap);
  }
  if (light_strategy) {
    p->prev.bsdf = sh->bsdf;
    p->prev.frame = sh->frame;
    p->prev.wo = wo;
    if (k == 0 && bs.delta) p->mis_a = 0.0f; /* the light strategy cannot connect at x1 */
  }
#ifdef SL_MIS_PROBE
  SL_PV_SET(k, mis_probe_vertex(h->tri, h->b1, h->b2, bs.delta));
#endif
  p->sigma = medium_after(s, sh, wo, wi, p->sigma);
#ifdef SL_FEATURE_THIN_SHADES
  /* Straight through a thin wall (PT): the next-event rays of the vertex before cross it
   * too (shadow_query.h), so an emitter reached beyond it is weighed against that vertex's
   * NEE, with its pdfs and the distance from it: the MIS state is kept. */
  const bool crossed = !light_strategy && !sel.length && bs.delta && bs.lobe == SL_LOBE_GLASS && sh->bsdf.thin &&
                       bs.wi.z * wo_l.z < 0.0f;
#else
  const bool crossed = false;
#endif
  if (!crossed) {
    p->prev_delta = bs.delta;
    p->fwd_w = bs.delta ? 1.0f : bs.pdf;
    p->prev_ng = sh->ng;
    p->prev_p = sh->p;
  }
  p->o = offset_ray_origin(sh->p, sh->ng, wi, s->g->ray_epsilon);
  p->d = wi;

  if (!sel.length && k + 1 >= s->g->rr_depth) {
    float q = roulette_end_probability(p->beta * p->eta_scale,
                                       light_strategy ? SL_ROULETTE_GAIN_BIDIR_CAMERA : SL_ROULETTE_GAIN_PT);
    if (sample_1d(ss, SL_STREAM_CAMERA, camera_dim(k, SL_DIM_RR)) < q) return false;
    p->beta /= 1.0f - q;
  }
  if (!is_valid_radiance(p->beta) || is_black(p->beta)) return false;
  p->k = k + 1;
  return true;
}

/* Traces one camera path through the film position `film` (pixels). When `record` is
 * not 0 the path's vertices (xyz, w = triangle index) are written there, up to
 * max_record of them, and record[max_record] receives the vertex count: tests compare
 * paths built from different sample sources. `light_strategy` is a compile-time
 * constant at every call; `sel` restricts the path to one length and strategy (MMLT). */
inline SplitRadiance camera_path_trace(const SceneData* s, SampleSource* ss, float2 film, __global float4* record,
                                       int max_record, const int light_strategy, PathSelect sel SL_PROBE_ARG) {
  SplitRadiance r;
  r.direct = r.indirect = (float3)(0.0f);
  CameraPath path;
  CameraPath* p = &path;
  camera_path_start(s, film, p);
  int nrec = 0;
  for (;;) {
    Hit h;
    if (!intersect_closest(s, p->o, p->d, SL_INF, &h)) {
      camera_path_escaped(s, p, light_strategy, sel, &r);
      break;
    }
    SurfaceHit sh;
    float3 wo, wo_l;
    bool scatters = camera_path_arrive(s, p, &h, &sh, &wo, &wo_l, light_strategy, sel, &r SL_PROBE_PASS);
    if (record && nrec < max_record) record[nrec++] = (float4)(sh.p, (float)h.tri);
    if (!scatters) break;
    camera_path_disperse(s, ss, p, &sh);

    ShadowQuery q;
    if (camera_path_nee(s, ss, p, &sh, wo, wo_l, light_strategy, sel, &q) && shadow_query_resolve(s, &q)) {
      add_split(&r, q.c, q.direct);
#ifdef SL_MIS_PROBE
      if (s->lights[q.light].type == SL_LIGHT_TRIANGLE) {
        SL_PV_SET(p->k, mis_probe_vertex(h.tri, h.b1, h.b2, false));
        SL_PV_SET(p->k + 1, mis_probe_vertex(s->lights[q.light].triangle, q.b.x, q.b.y, false));
        mis_probe_event(probe, SL_STRATEGY_EXPLICIT, p->k + 2, q.w, q.light, p->pv, false);
      }
#endif
    }
    if (!camera_path_scatter(s, ss, p, &h, &sh, wo, wo_l, light_strategy, sel)) break;
  }
  if (record) record[max_record] = (float4)((float)nrec, 0.0f, 0.0f, 0.0f);
  return r;
}

#ifdef SL_MIS_PROBE
#undef SL_PV_SET
#endif

#endif
