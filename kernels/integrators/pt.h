/* Path tracing with next-event estimation, combined with BSDF sampling by the power
 * heuristic, and unbiased Russian roulette. Every contribution is tagged when it is made:
 * direct (an emitter seen directly, or camera -> surface -> light) or indirect.
 *
 * Depth follows pbrt-v4's maxdepth: the emitter at vertex k was reached after k
 * scattering events; a vertex scatters only while k < max_depth. */
#ifndef SL_PT_H
#define SL_PT_H

typedef struct {
  float3 direct;
  float3 indirect;
} SplitRadiance;

inline void add_split(SplitRadiance* r, float3 c, bool direct) {
  if (!is_valid_radiance(c)) return; /* dropped whole: never a NaN or Inf in the film */
  if (direct) r->direct += c;
  else r->indirect += c;
}

/* Traces one camera path through pixel (px, py). When `record` is not 0 the path's
 * vertices (xyz, w = triangle index) are written there, up to max_record of them, and
 * record[max_record] receives the vertex count: tests compare paths built from
 * different sample sources. */
inline SplitRadiance pt_trace(const SceneData* s, SampleSource* ss, int px, int py, __global float4* record,
                              int max_record) {
  SplitRadiance r;
  r.direct = r.indirect = (float3)(0.0f);
  float2 up = sample_2d(ss, SL_STREAM_CAMERA, SL_DIM_PIXEL);
  float3 o = f4to3(s->cam->position);
  float3 d = camera_direction(s->cam, (float)px + up.x, (float)py + up.y);
  float3 beta = (float3)(1.0f);
  float3 sigma = (float3)(0.0f);
  float eta_scale = 1.0f;
  float prev_pdf = 0.0f;
  bool prev_delta = true; /* the camera "samples" its ray: emission seen directly has weight 1 */
  float3 prev_p = o;
  const float eps = s->g->ray_epsilon;
  const int max_depth = s->g->max_depth;
  int nrec = 0;

  for (int k = 0;; ++k) {
    Hit h;
    if (!intersect_closest(s, o, d, SL_INF, &h)) {
#ifdef SL_FEATURE_ENVIRONMENT
      if (s->g->env_light >= 0) {
        float w = prev_delta ? 1.0f : power_heuristic(prev_pdf, light_pdf_environment(s));
        add_split(&r, beta * f4to3(s->g->env_radiance) * w, k <= 1);
      }
#endif
      break;
    }
    beta *= medium_transmittance(sigma, h.t);
    SurfaceHit sh;
    surface_from_hit(s, &h, d, &sh);
    if (record && nrec < max_record) record[nrec++] = (float4)(sh.p, (float)h.tri);

    if (!is_black(sh.emission)) {
      int li = s->tri_info[h.tri].light;
      float w = prev_delta ? 1.0f : power_heuristic(prev_pdf, light_pdf_triangle(s, li, prev_p, sh.p, sh.ng));
      add_split(&r, beta * sh.emission * w, k <= 1);
    }
    if (k >= max_depth) break;

    float3 wo = -d;
    float3 wo_l = to_local(&sh.frame, wo);

    /* Next-event estimation. */
    if (s->g->num_lights > 0) {
      int li = light_select(s, sample_1d(ss, SL_STREAM_CONNECT, connect_dim(k, SL_DIM_NEE_SELECT)));
      LightSample ls;
      if (light_sample_li(s, li, sh.p, sample_2d(ss, SL_STREAM_CONNECT, connect_dim(k, SL_DIM_NEE_POS)), &ls)) {
        float3 wi_l = to_local(&sh.frame, ls.wi);
        if (sides_consistent(&sh, ls.wi, wi_l.z)) {
          float pdf_b;
          float3 f = bsdf_eval(&sh.bsdf, wo_l, wi_l, 1, &pdf_b);
          if (!is_black(f)) {
            float3 po = offset_ray_origin(sh.p, sh.ng, ls.wi, eps);
            float tmax = ls.dist < SL_INF ? ls.dist * (1.0f - 1e-4f) - eps : SL_INF;
            if (!occluded(s, po, ls.wi, tmax)) {
              float w = ls.delta ? 1.0f : power_heuristic(ls.pdf, pdf_b);
              float3 tr = ls.dist < SL_INF ? medium_transmittance(medium_after(s, &sh, wo, ls.wi, sigma), ls.dist)
                                           : (float3)(1.0f);
              add_split(&r, beta * f * (fabs(wi_l.z) * w / ls.pdf) * ls.li * tr, k == 0);
            }
          }
        }
      }
    }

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
    sigma = medium_after(s, &sh, wo, wi, sigma);
    prev_delta = bs.delta;
    prev_pdf = bs.pdf;
    prev_p = sh.p;
    o = offset_ray_origin(sh.p, sh.ng, wi, eps);
    d = wi;

    if (k + 1 >= s->g->rr_depth) {
      float q = fmax(0.0f, 1.0f - max3(beta) * eta_scale);
      if (sample_1d(ss, SL_STREAM_CAMERA, camera_dim(k, SL_DIM_RR)) < q) break;
      beta /= 1.0f - q;
    }
    if (!is_valid_radiance(beta) || is_black(beta)) break;
  }
  if (record) record[max_record] = (float4)((float)nrec, 0.0f, 0.0f, 0.0f);
  return r;
}

#endif
