/* Sample source: Owen-scrambled Sobol points per decision (PT, LT, IBPT; the default).
 *
 * u(stream, dim) is coordinate 0 or 1 of sample `index` of the 2D pattern of the
 * decision that dim belongs to (sampling/dims.h, sl_decision_dim), from the shared header
 * selmlt/sobol.h. As with the hash source nothing is stored and any decision can be
 * recomputed from (seed, path, sample); unlike it, a pixel's samples are stratified
 * together, which lowers the error of smooth integrands at equal sample counts. */
#ifndef SL_SOURCE_SOBOL_H
#define SL_SOURCE_SOBOL_H

#include "selmlt/sobol.h"

typedef struct {
  uint key;    /* seed and path (pixel or light path), not the sample */
  uint index;  /* the sample's index within its path's sequence */
} SampleSource;

inline void sample_source_init(SampleSource* s, uint seed, uint path, uint sample) {
  s->key = sl_path_key(seed, path, 0xffffffffu);
  s->index = sample;
}

inline float sample_1d(SampleSource* s, int stream, int dim) {
  int first = sl_decision_dim(stream, dim);
  return sl_sobol_uniform(s->key, s->index, stream, first, dim - first);
}

#endif
