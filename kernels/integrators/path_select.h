/* Restricting a path evaluation to one path length and one strategy.
 *
 * PT, LT and IBPT take every contribution a sub-path makes (length 0: all). MMLT's chains
 * each stand for paths of one length, and each state evaluates one strategy of it
 * (integrators/mmlt_path.h): the camera and light sub-path code then adds only that
 * contribution, stops as soon as it is made, skips the next-event estimation and
 * connections of other lengths, and plays no Russian roulette (a chain's length is fixed,
 * so the roulette would only add variance). The MIS weights do not change: they never
 * include the roulette. */
#ifndef SL_PATH_SELECT_H
#define SL_PATH_SELECT_H

typedef struct {
  int length;   /* path segments (1 = an emitter seen directly); 0 = every length */
  int strategy; /* SL_STRATEGY_* (integrators/mis.h) */
} PathSelect;

inline PathSelect path_select_all(void) {
  PathSelect p;
  p.length = 0;
  p.strategy = 0;
  return p;
}

inline bool path_select_takes(PathSelect sel, int length, int strategy) {
  return sel.length == 0 || (sel.length == length && sel.strategy == strategy);
}

/* One contribution and the pixel it belongs to (pixel < 0: none). */
typedef struct {
  float3 c;
  int pixel;
} PathContribution;

#endif
