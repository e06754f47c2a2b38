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
#include "integrators/mis.h"
#include "integrators/path_select.h"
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

/* `sel` restricts the path to one length (and the light strategy) and `out` then
 * receives that contribution (MMLT); otherwise every connection is splatted. */
inline void light_path_trace(const SceneData* s, SampleSource* ss, __global float4* splat_direct,
                             __global float4* splat_indirect, const int camera_strategies, PathSelect sel,
                             PathContribution* out SL_PROBE_ARG) {
  LightEmission e;
  if (!light_sample_emission(s, ss, &e)) return;
  const __global Light* light = &s->lights[e.index];
  const float eps = s->g->ray_epsilon;
  const int max_depth = s->g->max_depth;
  const float3 cam_p = f4to3(s->cam->position);
#ifdef SL_MIS_PROBE
  float4 pv[SL_PROBE_VERTS + 2];
#define SL_PV_SET(i, v) if ((i) < SL_PROBE_VERTS) pv[i] = (v)
  SL_PV_SET(0, mis_probe_vertex(light->triangle, e.b.x, e.b.y, false));
#endif

  /* The emitter seen by the camera (one segment): area lights only; a point light's
   * image is a delta no camera path can render, and distant lights' light vertex is at
   * infinity. */
  if (e.type == SL_LIGHT_TRIANGLE && path_select_takes(sel, 1, SL_STRATEGY_LIGHT)) {
    int pixel;
    float cos_cam, d2;
    if (camera_project(s->cam, e.p, &pixel, &cos_cam, &d2)) {
      float d = sqrt(d2);
      float3 wc = (cam_p - e.p) / d;
      float cos_l = dot(e.n, wc);
      if (cos_l > 0.0f || light->two_sided) {
        cos_l = fabs(cos_l);
        if (segment_unoccluded(s, e.p, e.n, cam_p, eps)) {
          float3 le = triangle_light_radiance(s, light, e.b.x, e.b.y, dot(e.n, wc) > 0.0f ? e.n : -e.n, wc);
          float pdf_cam = camera_pdf_dir(s->cam, cos_cam);
          float w = 1.0f;
          if (camera_strategies) w = mis_weight(pdf_area(pdf_cam, cos_l, d2) / e.pdf_vertex, 0.0f);
          splat_split(splat_direct, splat_indirect, out, pixel, le * (cos_l * pdf_cam / (d2 * e.pdf_vertex) * w), true);
#ifdef SL_MIS_PROBE
          mis_probe_event(probe, SL_STRATEGY_LIGHT, 1, w, e.index, pv, true);
#endif
        }
      }
    }
  }

  if (sel.length == 1) return;
  float3 o = e.type == SL_LIGHT_TRIANGLE ? offset_ray_origin(e.p, e.n, e.w, eps) : e.p;
  float3 d = e.w;
  float3 beta = e.beta;
  float3 throughput = (float3)(1.0f); /* beta / e.beta: what Russian roulette looks at */
  float3 sigma = (float3)(0.0f);
  float3 prev_p = e.p, prev_ng = e.n;
  /* MIS state (mis.h), every factor evaluated between vertex positions as the camera side
   * does: the running ratio b, r'_0 / f_0 once y2 is known, whether y1 scattered through a
   * delta lobe (then the explicit strategy cannot make the path), and y(m-1)'s BSDF, frame,
   * direction back to y(m-2) and lobe kind, with |cos| at y(m-2) and the squared length of
   * that segment. */
  float mis_b = 1.0f, r0_over_f0 = 0.0f, cos_prev = 1.0f, dist2 = 1.0f;
  bool y1_delta = false, prev_delta = false;
  BsdfParams prev_bsdf;
  Frame prev_frame;
  float3 prev_wo = (float3)(0.0f);

  for (int m = 1; m <= max_depth; ++m) {
    Hit h;
    if (!intersect_closest(s, o, d, SL_INF, &h)) break;
    beta *= medium_transmittance(sigma, h.t);
    SurfaceHit sh;
    surface_from_hit(s, &h, d, &sh);
    float3 seg = sh.p - prev_p;
    float seg_len2 = dot(seg, seg);
    float3 wseg = seg * rsqrt(seg_len2); /* y(m-1) -> y(m) between the positions */
    float cos_in = fabs(dot(sh.ng, wseg));
    if (camera_strategies) {
      /* f_m: the emission density for m = 1, the BSDF at y(m-1) after; and r'_(m-2): the
       * camera side samples y(m-2) from y(m-1), coming from y(m). */
      float fwd_area, rev = 1.0f;
      if (m == 1) {
        fwd_area = light_emit_density(s, light, e.n, light_is_distant(e.type) ? d : wseg, seg_len2, cos_in);
      } else {
        fwd_area = pdf_area(mis_pdf_between(&prev_bsdf, &prev_frame, prev_delta, prev_wo, wseg), cos_in, seg_len2);
        float pdf_rev = mis_pdf_between(&prev_bsdf, &prev_frame, prev_delta, wseg, prev_wo);
        if (m == 2) {
          r0_over_f0 = pdf_rev * light_vertex_receiver_factor(e.type, cos_prev, dist2) / e.pdf_vertex;
          y1_delta = prev_delta;
        } else {
          rev = pdf_area(pdf_rev, cos_prev, dist2);
        }
      }
      mis_b *= rev / fwd_area;
    }
    cos_prev = fabs(dot(prev_ng, wseg)); /* now at y(m-1), towards y(m) */
    dist2 = seg_len2;
    float3 wo = -wseg;
    float3 wo_l = to_local(&sh.frame, wo);
    /* Both sides check the directions they leave a vertex by. */
    if (!sides_consistent(&sh, wo, wo_l.z)) break;
    bool delta_surface = bsdf_all_delta(&sh.bsdf);

    /* Connect y_m to the camera: the light strategy, a path of m + 1 segments. */
    int pixel;
    float cos_cam, d2c;
    if (!delta_surface && path_select_takes(sel, m + 1, SL_STRATEGY_LIGHT) && camera_project(s->cam, sh.p, &pixel, &cos_cam, &d2c)) {
      float dc = sqrt(d2c);
      float3 wc = (cam_p - sh.p) / dc;
      float3 wc_l = to_local(&sh.frame, wc);
      if (sides_consistent(&sh, wc, wc_l.z)) {
        float pdf_unused;
        float3 f = bsdf_eval(&sh.bsdf, wo_l, wc_l, 0, &pdf_unused);
        if (!is_black(f)) {
          if (segment_unoccluded(s, sh.p, sh.ng, cam_p, eps)) {
            float pdf_cam = camera_pdf_dir(s->cam, cos_cam);
            float w = 1.0f;
            if (camera_strategies) {
              float r_m = pdf_area(pdf_cam, fabs(dot(sh.ng, wc)), d2c);
              /* r'_(m-1): the camera side samples y(m-1) from y_m, coming from the camera. */
              float pdf_rev = bsdf_pdf(&sh.bsdf, wc_l, wo_l);
              float rE, rI;
              if (m == 1) {
                rE = mis_b * r_m;
                rI = rE * pdf_rev * light_vertex_receiver_factor(e.type, cos_prev, dist2) / e.pdf_vertex;
              } else {
                rE = mis_b * r_m * pdf_area(pdf_rev, cos_prev, dist2);
                rI = rE * r0_over_f0;
                if (y1_delta) rE = 0.0f;
              }
              w = mis_weight(rE, rI);
            }
            float3 tr = medium_transmittance(medium_after(s, &sh, wo, wc, sigma), dc);
            float3 c = beta * f * (adjoint_shading_factor(&sh, wo, wc) * fabs(wc_l.z) * pdf_cam / d2c * w) * tr;
            splat_split(splat_direct, splat_indirect, out, pixel, c, m <= 1);
#ifdef SL_MIS_PROBE
            SL_PV_SET(m, mis_probe_vertex(h.tri, h.b1, h.b2, false));
            mis_probe_event(probe, SL_STRATEGY_LIGHT, m + 1, w, e.index, pv, true);
#endif
          }
        }
      }
    }
    if (m >= max_depth || (sel.length && m + 1 >= sel.length)) break;

    /* Continue by sampling the adjoint BSDF. */
    BsdfSample bs;
    float u_lobe = sample_1d(ss, SL_STREAM_LIGHT, light_dim(m - 1, SL_DIM_LOBE));
    float2 u_dir = sample_2d(ss, SL_STREAM_LIGHT, light_dim(m - 1, SL_DIM_DIRECTION));
    if (!bsdf_sample(&sh.bsdf, wo_l, u_lobe, u_dir, 0, &bs)) break;
    float3 wi = to_world(&sh.frame, bs.wi);
    if (!sides_consistent(&sh, wi, bs.wi.z)) break;
    float corr = adjoint_shading_factor(&sh, wo, wi);
    beta *= bs.weight * corr;
    throughput *= bs.weight * corr;
    if (camera_strategies) {
      prev_bsdf = sh.bsdf;
      prev_frame = sh.frame;
      prev_wo = wo;
      prev_delta = bs.delta;
    }
#ifdef SL_MIS_PROBE
    SL_PV_SET(m, mis_probe_vertex(h.tri, h.b1, h.b2, bs.delta));
#endif
    sigma = medium_after(s, &sh, wo, wi, sigma);
    prev_ng = sh.ng;
    prev_p = sh.p;
    o = offset_ray_origin(sh.p, sh.ng, wi, eps);
    d = wi;

    if (!sel.length && m >= s->g->rr_depth) {
      float q = fmax(0.0f, 1.0f - max3(throughput));
      if (sample_1d(ss, SL_STREAM_LIGHT, light_dim(m - 1, SL_DIM_RR)) < q) break;
      beta /= 1.0f - q;
      throughput /= 1.0f - q;
    }
    if (!is_valid_radiance(beta) || is_black(beta)) break;
  }
#ifdef SL_MIS_PROBE
#undef SL_PV_SET
#endif
}

#endif
