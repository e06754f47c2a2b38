/* G-buffer of the first hit through each pixel centre: object, material, depth, normal,
 * and whether the camera vertex is a delta surface (light tracing cannot see it). */
#include "common/prelude.h"

__kernel void gbuffer_render(SL_SCENE_PARAMS, __global GBufferTexel* gbuffer) {
  int pixel = get_global_id(0);
  SL_SCENE_INIT(s);
  int w = s.cam->width;
  if (pixel >= w * s.cam->height) return;
  float3 o = f4to3(s.cam->position);
  float3 d = camera_direction(s.cam, (float)(pixel % w) + 0.5f, (float)(pixel / w) + 0.5f);
  GBufferTexel g;
  Hit h;
  if (!intersect_closest(&s, o, d, SL_INF, &h)) {
    g.object = -1;
    g.material = -1;
    g.depth = 0.0f;
    g.flags = SL_GB_MISS;
    g.normal = (float4)(0.0f);
  } else {
    SurfaceHit sh;
    surface_from_hit(&s, &h, d, &sh);
    g.object = s.tri_info[h.tri].object;
    g.material = sh.material;
    g.depth = h.t;
    g.flags = bsdf_all_delta(&sh.bsdf) ? SL_GB_DELTA_CAMERA_VERTEX : 0;
    g.normal = (float4)(sh.ns, 0.0f);
  }
  gbuffer[pixel] = g;
}
