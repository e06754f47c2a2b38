/* The path a multiplexed MLT state stands for (Hachisuka et al. 2014), built by the same
 * camera and light sub-path code as PT, LT and IBPT.
 *
 * A chain samples paths of one length n (segments). Its state picks, from one dimension
 * of the connection stream, one of IBPT's strategies that can make such a path: the
 * implicit (the camera path hits an emitter), the explicit (next-event estimation at
 * the camera path's last vertex; not for n = 1) and the light strategy (the light path's
 * last vertex connected to the camera). The contribution is the strategy's IBPT-weighted
 * value divided by the probability 1/N of picking it: summed over the strategies the MIS
 * weights are 1, so the expectation over the choice is the path's full contribution.
 *
 * Units: the camera strategies place the film position uniformly on the whole film, the
 * light strategy lands where it projects; in both the value is the pixel estimate of one
 * sample of a 1-sample-per-pixel render, so the image is pixels x E[c at that pixel]. */
#ifndef SL_MMLT_PATH_H
#define SL_MMLT_PATH_H

#include "integrators/camera_path.h"
#include "integrators/light_path.h"

inline int mmlt_strategy_count(int length) { return length == 1 ? 2 : 3; }

/* The strategy a state uses, from its strategy dimension u: implicit, explicit, light in
 * that order (implicit, light for n = 1). */
inline int mmlt_strategy(int length, float u) {
  int n = mmlt_strategy_count(length);
  int i = min((int)(u * (float)n), n - 1);
  return length == 1 && i == 1 ? SL_STRATEGY_LIGHT : i;
}

/* The length and strategy a state's path is restricted to (its strategy dimension read). */
SL_PATH_STEP PathSelect mmlt_path_select(SampleSource* ss, int length) {
  PathSelect sel;
  sel.length = length;
  sel.strategy = mmlt_strategy(length, sample_1d(ss, SL_STREAM_CONNECT, connect_dim(0, SL_DIM_STRATEGY)));
  return sel;
}

/* A camera strategy's film position, uniform on the whole film, and its pixel. */
SL_PATH_STEP float2 mmlt_film_position(const SceneData* s, SampleSource* ss, int* pixel) {
  const int w = s->cam->width, h = s->cam->height;
  float2 film = sample_2d(ss, SL_STREAM_CAMERA, SL_DIM_PIXEL) * (float2)((float)w, (float)h);
  int px = min((int)film.x, w - 1), py = min((int)film.y, h - 1);
  *pixel = py * w + px;
  return film;
}

/* The selected strategy's value divided by the probability of picking it; nothing (pixel
 * -1) when it is not a valid radiance. */
SL_PATH_STEP PathContribution mmlt_path_finish(PathContribution pc, int length) {
  pc.c *= (float)mmlt_strategy_count(length);
  if (!is_valid_radiance(pc.c) || pc.pixel < 0) {
    pc.c = (float3)(0.0f);
    pc.pixel = -1;
  }
  return pc;
}

inline PathContribution mmlt_path_contribution(const SceneData* s, SampleSource* ss, int length) {
  PathContribution pc;
  pc.c = (float3)(0.0f);
  pc.pixel = -1;
  PathSelect sel = mmlt_path_select(ss, length);
  if (sel.strategy == SL_STRATEGY_LIGHT) {
    light_path_trace(s, ss, 0, 0, 1, sel, &pc);
  } else {
    float2 film = mmlt_film_position(s, ss, &pc.pixel);
    SplitRadiance r = camera_path_trace(s, ss, film, 0, 0, 1, sel);
    pc.c = r.direct + r.indirect;
  }
  return mmlt_path_finish(pc, length);
}

/* The chain's target function: luminance times the importance of the path's pixel. The
 * importance buffer holds two planes of width x height: the first for paths of more than
 * SL_DIRECT_MAX_LENGTH segments (indirect light), the second for direct light, so that a
 * caller can send direct light to MMLT only where its OMC method cannot render it (the
 * selective method with light tracing: pixels that see a mirror first). A zero there is
 * allowed: it removes those paths from the chains' space altogether. */
inline float mmlt_target(const SceneData* s, PathContribution pc, int length, __global const float* importance) {
  if (pc.pixel < 0) return 0.0f;
  int plane = length <= SL_DIRECT_MAX_LENGTH ? s->cam->width * s->cam->height : 0;
  float f = luminance(pc.c) * importance[plane + pc.pixel];
  return isfinite(f) && f > 0.0f ? f : 0.0f;
}

#endif
