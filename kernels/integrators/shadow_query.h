/* A contribution waiting for its shadow ray: next-event estimation on camera paths
 * (camera_path.h) and camera connections of light paths (light_path.h). The megakernels
 * test it at once; the wavefront kernels (kernels/wavefront/) queue it for a kernel of
 * shadow rays, which is why the test is a function of this record alone. */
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
#ifdef SL_MIS_PROBE
  int light;
  float2 b;
  float w;
#endif
} ShadowQuery;

SL_PATH_STEP bool shadow_query_unoccluded(const SceneData* s, const ShadowQuery* q) {
  const float eps = s->g->ray_epsilon;
  return q->finite ? segment_unoccluded(s, q->p, q->ng, q->q, eps)
                   : !occluded(s, offset_ray_origin(q->p, q->ng, q->q, eps), q->q, SL_INF);
}

#endif
