/* A contribution waiting for its shadow ray: next-event estimation on camera paths
 * (camera_path.h) and camera connections of light paths (light_path.h). The megakernels
 * test it at once; the wavefront kernels (kernels/wavefront/) queue it for a kernel of
 * shadow rays, which is why the test is a function of this record alone.
 *
 * The path tracer's next-event rays may cross thin-walled smooth transmissive walls (a
 * lamp's glass shade, a window pane: SL_FEATURE_THIN_SHADES), as its BSDF-sampled paths
 * do through their straight-through delta lobe: the straight line is the true path, so
 * the light behind is reached by NEE, as it must be when that light is a point. Both
 * strategies then estimate the same paths and weigh each other from the vertex before
 * the walls (camera_path_scatter keeps its MIS state across them). Only PT does this:
 * IBPT's and MMLT's weights count every strategy of a path, and there a wall is a
 * vertex. */
#ifndef SL_SHADOW_QUERY_H
#define SL_SHADOW_QUERY_H

#include "integrators/path_step.h"

typedef struct {
  float3 c;        /* the contribution, complete but for visibility */
  float3 p, ng;    /* the surface point it leaves from and its geometric normal */
  float3 q;        /* finite: the point to reach; else the direction to a distant light */
  int finite;
  int direct;      /* tagged direct (SL_DIRECT_MAX_LENGTH) */
  int pixel;       /* light paths: the pixel the camera connection lands on */
  int passes;      /* thin walls the ray may cross (PT, within --max-depth); 0: any hit blocks */
#ifdef SL_MIS_PROBE
  int light;
  float2 b;
  float w;
#endif
} ShadowQuery;

#ifdef SL_FEATURE_THIN_SHADES
/* The shadow ray of q, blocked by anything but up to q->passes thin walls, each crossing
 * scaling q->c by what the wall lets through (bsdf_thin_pass) and making the path one
 * of three segments or more (indirect, as its BSDF-sampled twin is tagged). Walls are
 * found nearest first, each from just beyond the last, aimed at q as segment_unoccluded
 * aims. */
inline bool shadow_query_cross_walls(const SceneData* s, ShadowQuery* q, float eps) {
  float3 o = offset_ray_origin(q->p, q->ng, q->finite ? q->q - q->p : q->q, eps);
  float3 through = (float3)(1.0f);
  int n = 0;
  for (;; ++n) {
    float3 d = q->q;
    float tmax = SL_INF;
    if (q->finite) {
      float3 v = q->q - o;
      float len = length(v);
      if (!(len > 0.0f)) break;
      d = v / len;
      tmax = len * (1.0f - 1e-4f) - eps;
    }
    Hit h;
    if (!intersect_closest(s, o, d, tmax, &h)) break;
    if (n >= q->passes) return false;
    SurfaceHit sh;
    surface_from_hit(s, &h, d, &sh);
    float3 wo_l = to_local(&sh.frame, -d);
    if (!sides_consistent(&sh, -d, wo_l.z)) return false; /* as the BSDF-sampled path stops */
    float3 t = bsdf_thin_pass(&sh.bsdf, wo_l);
    if (is_black(t)) return false;
    through *= t;
    o = offset_ray_origin(sh.p, sh.ng, d, eps);
  }
  q->c *= through;
  if (n > 0) q->direct = 0;
  return true;
}
#endif

/* Whether q's contribution arrives; q->c and q->direct then hold it as it arrives. Rays
 * that may cross walls pay for the walk only when something is in the way. */
SL_PATH_STEP bool shadow_query_resolve(const SceneData* s, ShadowQuery* q) {
  const float eps = s->g->ray_epsilon;
  bool clear = q->finite ? segment_unoccluded(s, q->p, q->ng, q->q, eps)
                        : !occluded(s, offset_ray_origin(q->p, q->ng, q->q, eps), q->q, SL_INF);
#ifdef SL_FEATURE_THIN_SHADES
  if (!clear && q->passes > 0) return shadow_query_cross_walls(s, q, eps);
#endif
  return clear;
}

#endif
