/* Sample source: numbers read from a plain array, u[(stream * stride + dim) * step].
 *
 * Used by tests to show that the path code draws only through the sample source (an
 * array filled with the hash generator's numbers gives the identical path), and by MMLT
 * replay. Dimensions past the array read 0.5. */
#ifndef SL_SOURCE_ARRAY_H
#define SL_SOURCE_ARRAY_H

typedef struct {
  __global const float* u;
  int stride;
  int step; /* 1, or MmltChain.coord_step for MMLT replay */
} SampleSource;

inline float sample_1d(SampleSource* s, int stream, int dim) {
  return dim < s->stride ? s->u[(stream * s->stride + dim) * s->step] : 0.5f;
}

#endif
