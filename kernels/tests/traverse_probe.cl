/* Traversal probe: runs intersect_closest() and occluded() of scene/traverse.h on rays
 * given by the host. tests/unit/test_traversal.cpp compares the answers with Embree and
 * bench/bench_rays.cpp times them.
 *
 * Rays: org[i].xyz origin, org[i].w = tmax; dir[i].xyz direction (not necessarily unit;
 * t is in units of |dir|). */
#include "common/prelude.h"

/* Closest hit: hit[i] = (t, as_float(triangle in BVH order, -1 on a miss), b1, b2). */
__kernel void probe_closest(SL_SCENE_PARAMS, __global const float4* org, __global const float4* dir,
                            __global float4* hit, int n) {
  int i = get_global_id(0);
  if (i >= n) return;
  SL_SCENE_INIT(s);
  float4 o = org[i];
  Hit h;
  bool any = intersect_closest(&s, f4to3(o), f4to3(dir[i]), o.w, &h);
  hit[i] = (float4)(any ? h.t : o.w, as_float(any ? h.tri : -1), h.b1, h.b2);
}

/* Any hit: occ[i] = 1 when something blocks 0 < t < tmax, else 0. */
__kernel void probe_occluded(SL_SCENE_PARAMS, __global const float4* org, __global const float4* dir,
                             __global int* occ, int n) {
  int i = get_global_id(0);
  if (i >= n) return;
  SL_SCENE_INIT(s);
  float4 o = org[i];
  occ[i] = occluded(&s, f4to3(o), f4to3(dir[i]), o.w) ? 1 : 0;
}
