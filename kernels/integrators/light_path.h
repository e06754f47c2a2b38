/* Light sub-paths: light tracing and IBPT's light strategy. A path starts on an emitter
 * (lights/emission.h), and every vertex that is not purely specular is connected to the
 * camera and splatted to the pixel it projects to. With `camera_strategies` the splat is
 * weighted by MIS against the two camera strategies (mis.h); without, every connection
 * counts in full (pure light tracing).
 *
 * Light carries importance-adjoint quantities: the BSDF is evaluated with radiance = 0,
 * and shading normals get Veach's correction |wo.ns| |wi.ng| / (|wo.ng| |wi.ns|), so that
 * light tracing and path tracing agree pixel by pixel in expectation. The camera connection
 * adds We * cos_camera / d^2 = camera_pdf_dir / d^2 (camera.h). Splats are per light path;
 * with one light path per pixel sample, the film divides by the samples per pixel.
 *
 * A connection made at y_m (m scattering events) is a path of m + 1 segments: direct
 * when m <= 1, as the camera side counts it. */
#ifndef SL_LIGHT_PATH_H
#define SL_LIGHT_PATH_H

#include "film/splat.h"
#include "integrators/dispersion.h"
#include "integrators/mis.h"
#include "integrators/path_select.h"
#include "integrators/path_step.h"
#include "integrators/roulette.h"
#include "integrators/shadow_query.h"
#include "lights/emission.h"

/* Shading-normal correction of the adjoint BSDF for a light path arriving from wo and
 * leaving along wi (both world space, pointing away from the surface), with the cosine
 * |wi.ns| of the estimator already applied: the factor that turns it into |wi.ng| |wo.ns| / |wo.ng|. */
inline float adjoint_shading_factor(const SurfaceHit* sh, float3 wo, float3 wi) {
  float on = fabs(dot(wo, sh->ns)), og = fabs(dot(wo, sh->ng));
  float in = fabs(dot(wi, sh->ns)), ig = fabs(dot(wi, sh->ng));
  if (!(og > 0.0f) || !(in > 0.0f)) return 0.0f;
  return on * ig / (og * in);
}

/* Splats one contribution of the light sub-path to `pixel`, split by path length; or,
 * when `out` is not 0 (one selected contribution, MMLT), hands it back instead. */
inline void splat_split(__global float4* splat_direct, __global float4* splat_indirect, PathContribution* out,
                        int pixel, float3 c, bool direct) {
  if (!is_valid_radiance(c) || is_black(c)) return;
  if (out) {
    out->c = c;
    out->pixel = pixel;
    return;
  }
  splat_add(direct ? splat_direct : splat_indirect, pixel, c);
}

/* The state a light path carries from one vertex to the next, cut at the points where the
 * wavefront renderer (kernels/wavefront/) stores it between kernels, as CameraPath is.
 * MIS state (mis.h), every factor evaluated between vertex positions as the camera side
 * does: the running ratio b, r'_0 / f_0 once y2 is known, whether y1 scattered through a
 * delta lobe (then the explicit strategy cannot make the path), and y(m-1)'s BSDF, frame,
 * direction back to y(m-2) and lobe kind, with |cos| at y(m-2) and the squared length of
 * that segment. The emission and the fields after prev_ng are read only with the camera
 * strategies (IBPT, MMLT). */
typedef struct {
  float3 o, d; /* the ray to y_m */
  float3 beta;
  float3 throughput; /* beta / e.beta: what Russian roulette looks at */
  float3 sigma;
  float3 prev_p;
  int m;
  float3 prev_ng;
  LightEmission e;
  float mis_b, r0_over_f0, cos_prev, dist2;
  int y1_delta, prev_delta;
  int dispersed; /* beta carries its wavelength's weight (integrators/dispersion.h) */
  MisScatterVertex prev; /* the last vertex's BSDF, frame and direction back (mis.h) */
#ifdef SL_MIS_PROBE
  float4 pv[SL_PROBE_VERTS + 2];
#endif
} LightPath;

#ifdef SL_MIS_PROBE
#define SL_PV_SET(i, v) if ((i) < SL_PROBE_VERTS) p->pv[i] = (v)
#endif

/* Samples the emission (light stream) and sets up the path's first ray; false when the
 * scene emits nothing. */
SL_PATH_STEP bool light_path_start(const SceneData* s, SampleSource* ss, LightPath* p) {
  LightEmission* e = &p->e;
  if (!light_sample_emission(s, ss, e)) return false;
  p->o = e->type == SL_LIGHT_TRIANGLE ? offset_ray_origin(e->p, e->n, e->w, s->g->ray_epsilon) : e->p;
  p->d = e->w;
  p->beta = e->beta;
  p->throughput = (float3)(1.0f);
  p->sigma = (float3)(0.0f);
  p->prev_p = e->p;
  p->prev_ng = e->n;
  p->m = 1;
  p->mis_b = 1.0f;
  p->r0_over_f0 = 0.0f;
  p->cos_prev = 1.0f;
  p->dist2 = 1.0f;
  p->y1_delta = p->prev_delta = 0;
  p->dispersed = 0;
  p->prev.wo = (float3)(0.0f);
#ifdef SL_MIS_PROBE
  SL_PV_SET(0, mis_probe_vertex(s->lights[e->index].triangle, e->b.x, e->b.y, false));
#endif
  return true;
}

/* The emitter seen by the camera (one segment): area lights only; a point light's image
 * is a delta no camera path can render, and distant lights' light vertex is at infinity.
 * True when it contributes, pending the shadow ray to the camera. */
SL_PATH_STEP bool light_path_connect_emitter(const SceneData* s, const LightPath* p, const int camera_strategies,
                                       PathSelect sel, ShadowQuery* q) {
  const LightEmission* e = &p->e;
  if (!(e->type == SL_LIGHT_TRIANGLE && path_select_takes(sel, 1, SL_STRATEGY_LIGHT))) return false;
  const __global Light* light = &s->lights[e->index];
  const float3 cam_p = f4to3(s->cam->position);
  int pixel;
  float cos_cam, d2;
  if (!camera_project(s->cam, e->p, &pixel, &cos_cam, &d2)) return false;
  float d = sqrt(d2);
  float3 wc = (cam_p - e->p) / d;
  float cos_l = dot(e->n, wc);
  if (!(cos_l > 0.0f || light->two_sided)) return false;
  cos_l = fabs(cos_l);
  float3 le = triangle_light_radiance(s, light, e->b.x, e->b.y, dot(e->n, wc) > 0.0f ? e->n : -e->n, wc);
  float pdf_cam = camera_pdf_dir(s->cam, cos_cam);
  float w = 1.0f;
  if (camera_strategies) w = mis_weight(pdf_area(pdf_cam, cos_l, d2) / e->pdf_vertex, 0.0f);
  q->c = le * (cos_l * pdf_cam / (d2 * e->pdf_vertex) * w);
  q->p = e->p;
  q->ng = e->n;
  q->q = cam_p;
  q->finite = 1;
  q->direct = 1;
  q->pixel = pixel;
  q->passes = 0;
#ifdef SL_MIS_PROBE
  q->light = e->index;
  q->w = w;
#endif
  return true;
}

/* The ray hit y_m = h: the surface (sh) and the MIS state brought to it. True when the
 * path can leave y_m; then *wo (towards y(m-1), between positions) and *wo_l are set. */
SL_PATH_STEP bool light_path_arrive(const SceneData* s, LightPath* p, const Hit* h, SurfaceHit* sh, float3* wo_out,
                              float3* wo_l_out, const int camera_strategies) {
  const int m = p->m;
  p->beta *= medium_transmittance(p->sigma, h->t);
  surface_from_hit(s, h, p->d, sh);
  float3 seg = sh->p - p->prev_p;
  float seg_len2 = dot(seg, seg);
  float3 wseg = seg * rsqrt(seg_len2); /* y(m-1) -> y(m) between the positions */
  float cos_in = fabs(dot(sh->ng, wseg));
  if (camera_strategies) {
    /* f_m: the emission density for m = 1, the BSDF at y(m-1) after; and r'_(m-2): the
     * camera side samples y(m-2) from y(m-1), coming from y(m). */
    const LightEmission* e = &p->e;
    float fwd_area, rev = 1.0f;
    if (m == 1) {
      fwd_area = light_emit_density(s, &s->lights[e->index], e->n, light_is_distant(e->type) ? p->d : wseg, seg_len2,
                                    cos_in);
    } else {
      fwd_area = pdf_area(mis_pdf_between(&p->prev.bsdf, &p->prev.frame, p->prev_delta, p->prev.wo, wseg), cos_in,
                          seg_len2);
      float pdf_rev = mis_pdf_between(&p->prev.bsdf, &p->prev.frame, p->prev_delta, wseg, p->prev.wo);
      if (m == 2) {
        p->r0_over_f0 = pdf_rev * light_vertex_receiver_factor(e->type, p->cos_prev, p->dist2) / e->pdf_vertex;
        p->y1_delta = p->prev_delta;
      } else {
        rev = pdf_area(pdf_rev, p->cos_prev, p->dist2);
      }
    }
    p->mis_b *= rev / fwd_area;
  }
  p->cos_prev = fabs(dot(p->prev_ng, wseg)); /* now at y(m-1), towards y(m) */
  p->dist2 = seg_len2;
  float3 wo = -wseg;
  float3 wo_l = to_local(&sh->frame, wo);
  /* Both sides check the directions they leave a vertex by. */
  if (!sides_consistent(sh, wo, wo_l.z)) return false;
  *wo_out = wo;
  *wo_l_out = wo_l;
  return true;
}

/* The path can leave y_m (light_path_arrive said so): a dispersive material there takes
 * the sample's wavelength before its BSDF is used (integrators/dispersion.h). */
SL_PATH_STEP void light_path_disperse(const SceneData* s, SampleSource* ss, LightPath* p, SurfaceHit* sh) {
  float3 w = path_disperse(s, ss, sh, &p->dispersed);
  p->beta *= w;
  p->throughput *= w;
}

/* Connects y_m to the camera: the light strategy, a path of m + 1 segments. True when it
 * contributes, pending the shadow ray. */
SL_PATH_STEP bool light_path_connect(const SceneData* s, const LightPath* p, const SurfaceHit* sh, float3 wo, float3 wo_l,
                               const int camera_strategies, PathSelect sel, ShadowQuery* q) {
  const int m = p->m;
  if (bsdf_all_delta(&sh->bsdf) || !path_select_takes(sel, m + 1, SL_STRATEGY_LIGHT)) return false;
  int pixel;
  float cos_cam, d2c;
  if (!camera_project(s->cam, sh->p, &pixel, &cos_cam, &d2c)) return false;
  const float3 cam_p = f4to3(s->cam->position);
  float dc = sqrt(d2c);
  float3 wc = (cam_p - sh->p) / dc;
  float3 wc_l = to_local(&sh->frame, wc);
  if (!sides_consistent(sh, wc, wc_l.z)) return false;
  float pdf_unused;
  float3 f = bsdf_eval(&sh->bsdf, wo_l, wc_l, 0, &pdf_unused);
  if (is_black(f)) return false;
  float pdf_cam = camera_pdf_dir(s->cam, cos_cam);
  float w = 1.0f;
  if (camera_strategies) {
    float r_m = pdf_area(pdf_cam, fabs(dot(sh->ng, wc)), d2c);
    /* r'_(m-1): the camera side samples y(m-1) from y_m, coming from the camera. */
    float pdf_rev = bsdf_pdf(&sh->bsdf, wc_l, wo_l);
    float rE, rI;
    if (m == 1) {
      rE = p->mis_b * r_m;
      rI = rE * pdf_rev * light_vertex_receiver_factor(p->e.type, p->cos_prev, p->dist2) / p->e.pdf_vertex;
    } else {
      rE = p->mis_b * r_m * pdf_area(pdf_rev, p->cos_prev, p->dist2);
      rI = rE * p->r0_over_f0;
      if (p->y1_delta) rE = 0.0f;
    }
    w = mis_weight(rE, rI);
  }
  float3 tr = medium_transmittance(medium_after(s, sh, wo, wc, p->sigma), dc);
  q->c = p->beta * f * (adjoint_shading_factor(sh, wo, wc) * fabs(wc_l.z) * pdf_cam / d2c * w) * tr;
  q->p = sh->p;
  q->ng = sh->ng;
  q->q = cam_p;
  q->finite = 1;
  q->direct = m <= 1;
  q->pixel = pixel;
  q->passes = 0;
#ifdef SL_MIS_PROBE
  q->light = p->e.index;
  q->w = w;
#endif
  return true;
}

/* Continues from y_m by sampling the adjoint BSDF, with Russian roulette: true when the
 * path goes on (p then holds the ray to y(m+1)). */
SL_PATH_STEP bool light_path_scatter(const SceneData* s, SampleSource* ss, LightPath* p, const Hit* h, const SurfaceHit* sh,
                               float3 wo, float3 wo_l, const int camera_strategies, PathSelect sel) {
  const int m = p->m;
  if (m >= s->g->max_depth || (sel.length && m + 1 >= sel.length)) return false;
  BsdfSample bs;
  float u_lobe = sample_1d(ss, SL_STREAM_LIGHT, light_dim(m - 1, SL_DIM_LOBE));
  float2 u_dir = sample_2d(ss, SL_STREAM_LIGHT, light_dim(m - 1, SL_DIM_DIRECTION));
  if (!bsdf_sample(&sh->bsdf, wo_l, u_lobe, u_dir, 0, &bs)) return false;
  float3 wi = to_world(&sh->frame, bs.wi);
  if (!sides_consistent(sh, wi, bs.wi.z)) return false;
  float corr = adjoint_shading_factor(sh, wo, wi);
  p->beta *= bs.weight * corr;
  p->throughput *= bs.weight * corr;
  if (camera_strategies) {
    p->prev.bsdf = sh->bsdf;
    p->prev.frame = sh->frame;
    p->prev.wo = wo;
    p->prev_delta = bs.delta;
  }
#ifdef SL_MIS_PROBE
  SL_PV_SET(m, mis_probe_vertex(h->tri, h->b1, h->b2, bs.delta));
#endif
  p->sigma = medium_after(s, sh, wo, wi, p->sigma);
  p->prev_ng = sh->ng;
  p->prev_p = sh->p;
  p->o = offset_ray_origin(sh->p, sh->ng, wi, s->g->ray_epsilon);
  p->d = wi;

  if (!sel.length && m >= s->g->rr_depth) {
    float q = roulette_end_probability(p->throughput, SL_ROULETTE_GAIN_LIGHT);
    if (sample_1d(ss, SL_STREAM_LIGHT, light_dim(m - 1, SL_DIM_RR)) < q) return false;
    p->beta /= 1.0f - q;
    p->throughput /= 1.0f - q;
  }
  if (!is_valid_radiance(p->beta) || is_black(p->beta)) return false;
  p->m = m + 1;
  return true;
}

/* `sel` restricts the path to one length (and the light strategy) and `out` then
 * receives that contribution (MMLT); otherwise every connection is splatted. */
inline void light_path_trace(const SceneData* s, SampleSource* ss, __global float4* splat_direct,
                             __global float4* splat_indirect, const int camera_strategies, PathSelect sel,
                             PathContribution* out SL_PROBE_ARG) {
  LightPath path;
  LightPath* p = &path;
  if (!light_path_start(s, ss, p)) return;
  ShadowQuery q;
  if (light_path_connect_emitter(s, p, camera_strategies, sel, &q) && shadow_query_resolve(s, &q)) {
    splat_split(splat_direct, splat_indirect, out, q.pixel, q.c, q.direct);
#ifdef SL_MIS_PROBE
    mis_probe_event(probe, SL_STRATEGY_LIGHT, 1, q.w, q.light, p->pv, true);
#endif
  }
  if (sel.length == 1) return;
  for (;;) {
    Hit h;
    if (!intersect_closest(s, p->o, p->d, SL_INF, &h)) break;
    SurfaceHit sh;
    float3 wo, wo_l;
    if (!light_path_arrive(s, p, &h, &sh, &wo, &wo_l, camera_strategies)) break;
    light_path_disperse(s, ss, p, &sh);
    if (light_path_connect(s, p, &sh, wo, wo_l, camera_strategies, sel, &q) && shadow_query_resolve(s, &q)) {
      splat_split(splat_direct, splat_indirect, out, q.pixel, q.c, q.direct);
#ifdef SL_MIS_PROBE
      SL_PV_SET(p->m, mis_probe_vertex(h.tri, h.b1, h.b2, false));
      mis_probe_event(probe, SL_STRATEGY_LIGHT, p->m + 1, q.w, q.light, p->pv, true);
#endif
    }
    if (!light_path_scatter(s, ss, p, &h, &sh, wo, wo_l, camera_strategies, sel)) break;
  }
}

#ifdef SL_MIS_PROBE
#undef SL_PV_SET
#endif

#endif
