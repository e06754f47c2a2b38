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

#include "integrators/mis.h"
#include "integrators/path_select.h"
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

/* Traces one camera path through the film position `film` (pixels). When `record` is
 * not 0 the path's vertices (xyz, w = triangle index) are written there, up to
 * max_record of them, and record[max_record] receives the vertex count: tests compare
 * paths built from different sample sources. `light_strategy` is a compile-time
 * constant at every call; `sel` restricts the path to one length and strategy (MMLT). */
inline SplitRadiance camera_path_trace(const SceneData* s, SampleSource* ss, float2 film, __global float4* record,
                                       int max_record, const int light_strategy, PathSelect sel SL_PROBE_ARG) {
  SplitRadiance r;
  r.direct = r.indirect = (float3)(0.0f);
  float3 o = f4to3(s->cam->position);
  float3 d = camera_direction(s->cam, film.x, film.y);
  float3 beta = (float3)(1.0f);
  float3 sigma = (float3)(0.0f);
  float eta_scale = 1.0f;
  bool prev_delta = true; /* x(j-1) is the camera or scattered by a delta lobe: no explicit strategy */
  float3 prev_p = o, prev_ng = (float3)(0.0f);
  const float eps = s->g->ray_epsilon;
  const int max_depth = s->g->max_depth;
  int nrec = 0;
  /* MIS state (mis.h). fwd_w: solid-angle pdf of the direction from x(j-1) to x(j) (the
   * camera's for j = 1, pseudo 1 after a delta lobe); mis_a: the running ratio a. Under
   * the light strategy every factor is evaluated between vertex positions, as the light
   * side evaluates it, not along the rays (which start off the surface): so x(j-1)'s
   * BSDF, frame and direction back to x(j-2) are kept, with |cos| at x(j-2) and the
   * squared length of that segment. */
  float fwd_w = camera_pdf_dir(s->cam, dot(d, f4to3(s->cam->forward)));
  float mis_a = 1.0f, cos_prev = 1.0f, dist2 = 1.0f;
  BsdfParams prev_bsdf;
  Frame prev_frame;
  float3 prev_wo = (float3)(0.0f);
#ifdef SL_MIS_PROBE
  float4 pv[SL_PROBE_VERTS + 2];
#define SL_PV_SET(i, v) if ((i) < SL_PROBE_VERTS) pv[i] = (v)
#endif

  for (int k = 0;; ++k) {
    Hit h;
    if (!intersect_closest(s, o, d, SL_INF, &h)) {
#ifdef SL_FEATURE_ENVIRONMENT
      if (s->g->env_light >= 0 && path_select_takes(sel, k + 1, SL_STRATEGY_IMPLICIT)) {
        const __global Light* el = &s->lights[s->g->env_light];
        float pl = light_pdf_vertex(el);
        float rE = prev_delta ? 0.0f : pl / fwd_w;
        float rL = 0.0f;
        if (light_strategy && k > 0) {
          /* x(j) is at infinity along d: its c is fwd_w itself (solid angle). */
          float rev = k == 1 ? 1.0f : pdf_area(mis_pdf_between(&prev_bsdf, &prev_frame, prev_delta, d, prev_wo), cos_prev,
                                               dist2);
          rL = pl * light_emit_density(s, el, (float3)(0.0f), -d, 1.0f, fabs(dot(prev_ng, d))) * mis_a * rev / fwd_w;
        }
        add_split(&r, beta * f4to3(s->g->env_radiance) * mis_weight(rE, rL), k <= 1);
      }
#endif
      break;
    }
    beta *= medium_transmittance(sigma, h.t);
    SurfaceHit sh;
    surface_from_hit(s, &h, d, &sh);
    if (record && nrec < max_record) record[nrec++] = (float4)(sh.p, (float)h.tri);
    float3 seg = sh.p - prev_p;
    float seg_len2 = dot(seg, seg);
    /* The direction from x(j-1) to x(j) between the positions (the camera ray starts at
     * the camera itself: there it is d). */
    float3 wseg = k == 0 ? d : seg * rsqrt(seg_len2);
    float fwd_area;
    if (light_strategy && k > 0) {
      /* r_(j-2): the light side samples x(j-2) from x(j-1), coming from x(j). */
      float rev = k == 1 ? 1.0f : pdf_area(mis_pdf_between(&prev_bsdf, &prev_frame, prev_delta, wseg, prev_wo), cos_prev,
                                           dist2);
      fwd_w = mis_pdf_between(&prev_bsdf, &prev_frame, prev_delta, prev_wo, wseg);
      cos_prev = fabs(dot(prev_ng, wseg)); /* now at x(j-1), towards x(j) */
      dist2 = seg_len2;
      fwd_area = pdf_area(fwd_w, fabs(dot(sh.ng, wseg)), dist2); /* c_j */
      mis_a *= rev / fwd_area;
    } else {
      cos_prev = fabs(dot(prev_ng, wseg));
      dist2 = seg_len2;
      fwd_area = pdf_area(fwd_w, fabs(dot(sh.ng, wseg)), dist2);
      if (light_strategy) mis_a /= fwd_area;
    }

    if (!is_black(sh.emission) && path_select_takes(sel, k + 1, SL_STRATEGY_IMPLICIT)) {
      int li = s->tri_info[h.tri].light;
      const __global Light* l = &s->lights[li];
      float pl = light_pdf_vertex(l);
      float rE = prev_delta ? 0.0f : pl / fwd_area;
      float rL = 0.0f;
      if (light_strategy) {
        float3 n_out = dot(sh.ng, d) < 0.0f ? sh.ng : -sh.ng; /* the face that emits towards x(j-1) */
        float e = k == 0 ? 1.0f : light_emit_density(s, l, n_out, -wseg, dist2, cos_prev);
        rL = pl * e * mis_a;
      }
      float w = mis_weight(rE, rL);
      add_split(&r, beta * sh.emission * w, k <= 1);
#ifdef SL_MIS_PROBE
      SL_PV_SET(k, mis_probe_vertex(h.tri, h.b1, h.b2, false));
      mis_probe_event(probe, SL_STRATEGY_IMPLICIT, k + 1, w, li, pv, false);
#endif
    }
    if (k >= max_depth || (sel.length && k + 1 >= sel.length)) break;

    float3 wo = -wseg; /* between positions, as the light side sees this vertex */
    float3 wo_l = to_local(&sh.frame, wo);
    /* The light side makes the same check where it leaves a vertex towards the camera. */
    if (!sides_consistent(&sh, wo, wo_l.z)) break;

    /* Next-event estimation: the explicit strategy. */
    if (s->g->num_lights > 0 && path_select_takes(sel, k + 2, SL_STRATEGY_EXPLICIT)) {
      int li = light_select(s, sample_1d(ss, SL_STREAM_CONNECT, connect_dim(k, SL_DIM_NEE_SELECT)));
      LightSample ls;
      if (light_sample_li(s, li, sh.p, sample_2d(ss, SL_STREAM_CONNECT, connect_dim(k, SL_DIM_NEE_POS)), &ls)) {
        float3 wi_l = to_local(&sh.frame, ls.wi);
        if (sides_consistent(&sh, ls.wi, wi_l.z)) {
          float pdf_b;
          float3 f = bsdf_eval(&sh.bsdf, wo_l, wi_l, 1, &pdf_b);
          if (!is_black(f)) {
            bool visible = ls.dist < SL_INF ? segment_unoccluded(s, sh.p, sh.ng, ls.p, eps)
                                            : !occluded(s, offset_ray_origin(sh.p, sh.ng, ls.wi, eps), ls.wi, SL_INF);
            if (visible) {
              /* Ratios in solid angle at x(j): the cosine at the light cancels. */
              float rI = ls.delta ? 0.0f : pdf_b / ls.pdf;
              float rL = 0.0f;
              if (light_strategy) {
                const __global Light* l = &s->lights[li];
                float d2 = ls.dist < SL_INF ? sqr(ls.dist) : 1.0f;
                float e = light_emit_density(s, l, ls.n, -ls.wi, d2, fabs(dot(sh.ng, ls.wi)));
                /* r_(j-1): the light side samples x(j-1) from x(j), coming from the light. */
                float rev = k == 0 ? 1.0f : pdf_area(bsdf_pdf(&sh.bsdf, wi_l, wo_l), cos_prev, dist2);
                rL = e * rev * mis_a;
              }
              float w = mis_weight(rI, rL);
              float3 tr = ls.dist < SL_INF ? medium_transmittance(medium_after(s, &sh, wo, ls.wi, sigma), ls.dist)
                                           : (float3)(1.0f);
              add_split(&r, beta * f * (fabs(wi_l.z) * w / ls.pdf) * ls.li * tr, k == 0);
#ifdef SL_MIS_PROBE
              if (s->lights[li].type == SL_LIGHT_TRIANGLE) {
                SL_PV_SET(k, mis_probe_vertex(h.tri, h.b1, h.b2, false));
                SL_PV_SET(k + 1, mis_probe_vertex(s->lights[li].triangle, ls.b.x, ls.b.y, false));
                mis_probe_event(probe, SL_STRATEGY_EXPLICIT, k + 2, w, li, pv, false);
              }
#endif
            }
          }
        }
      }
    }

    if (sel.length && sel.strategy == SL_STRATEGY_EXPLICIT && k + 2 >= sel.length) break;

    /* Continue the path by sampling the BSDF. */
    BsdfSample bs;
    float u_lobe = sample_1d(ss, SL_STREAM_CAMERA, camera_dim(k, SL_DIM_LOBE));
    float2 u_dir = sample_2d(ss, SL_STREAM_CAMERA, camera_dim(k, SL_DIM_DIRECTION));
    if (!bsdf_sample(&sh.bsdf, wo_l, u_lobe, u_dir, 1, &bs)) break;
    float3 wi = to_world(&sh.frame, bs.wi);
    if (!sides_consistent(&sh, wi, bs.wi.z)) break;
    beta *= bs.weight;
    if (bs.wi.z * wo_l.z < 0.0f && !sh.bsdf.thin && bs.lobe == SL_LOBE_GLASS) {
      /* Refraction scaled beta by 1/eta^2; roulette looks at beta without it. */
      float etap = wo_l.z > 0.0f ? sh.bsdf.ior : 1.0f / sh.bsdf.ior;
      eta_scale *= sqr(etap);
    }
    if (light_strategy) {
      prev_bsdf = sh.bsdf;
      prev_frame = sh.frame;
      prev_wo = wo;
      if (k == 0 && bs.delta) mis_a = 0.0f; /* the light strategy cannot connect at x1 */
    }
#ifdef SL_MIS_PROBE
    SL_PV_SET(k, mis_probe_vertex(h.tri, h.b1, h.b2, bs.delta));
#endif
    sigma = medium_after(s, &sh, wo, wi, sigma);
    prev_delta = bs.delta;
    fwd_w = bs.delta ? 1.0f : bs.pdf;
    prev_ng = sh.ng;
    prev_p = sh.p;
    o = offset_ray_origin(sh.p, sh.ng, wi, eps);
    d = wi;

    if (!sel.length && k + 1 >= s->g->rr_depth) {
      float q = fmax(0.0f, 1.0f - max3(beta) * eta_scale);
      if (sample_1d(ss, SL_STREAM_CAMERA, camera_dim(k, SL_DIM_RR)) < q) break;
      beta /= 1.0f - q;
    }
    if (!is_valid_radiance(beta) || is_black(beta)) break;
  }
  if (record) record[max_record] = (float4)((float)nrec, 0.0f, 0.0f, 0.0f);
  return r;
#ifdef SL_MIS_PROBE
#undef SL_PV_SET
#endif
}

#endif
