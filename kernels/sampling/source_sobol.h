/* Sample source: Owen-scrambled Sobol points per decision for the first vertices (PT, LT,
 * IBPT; the default), the hash source's numbers after them.
 *
 * u(stream, dim) is coordinate 0 or 1 of sample `index` of the 2D pattern of the
 * decision that dim belongs to (sampling/dims.h, sl_decision_dim), from the shared header
 * selmlt/sobol.h, while the decision's vertex is below SL_SOBOL_VERTICES. As with the
 * hash source nothing is stored and any decision can be recomputed from (seed, path,
 * sample); unlike it, a pixel's samples are stratified together, which lowers the error
 * of smooth integrands at equal sample counts. */
#ifndef SL_SOURCE_SOBOL_H
#define SL_SOURCE_SOBOL_H

#include "selmlt/sobol.h"

typedef struct {
  uint key;       /* seed and path (pixel or light path), not the sample: the patterns' */
  uint index;     /* the sample's index within its path's sequence */
  uint hash_key;  /* sl_path_key(seed, path, sample): the numbers of deeper vertices */
} SampleSource;

inline void sample_source_init(SampleSource* s, uint seed, uint path, uint sample) {
  s->key = sl_path_key(seed, path, 0xffffffffu);
  s->index = sample;
  s->hash_key = sl_path_key(seed, path, sample);
}

inline float sample_1d(SampleSource* s, int stream, int dim) {
  int first = sl_decision_dim(stream, dim);
  if (sl_decision_vertex(stream, first) >= SL_SOBOL_VERTICES) return sl_hash_uniform(s->hash_key, stream, dim);
  return sl_sobol_uniform(s->key, s->index, stream, first, dim - first);
}

/* Both coordinates of a 2D decision (dim its first, as every sample_2d call is: dims.h)
 * from one seed and one index scramble: the same numbers as two sample_1d calls. */
#define SL_SOURCE_HAS_SAMPLE_2D
inline float2 sample_2d(SampleSource* s, int stream, int dim) {
  if (sl_decision_vertex(stream, dim) >= SL_SOBOL_VERTICES)
    return (float2)(sl_hash_uniform(s->hash_key, stream, dim), sl_hash_uniform(s->hash_key, stream, dim + 1));
  uint seed = sl_sobol_seed(s->key, stream, dim);
  uint shuffled = sl_owen_scramble(s->index, seed);
  return (float2)(sl_sobol_coordinate(shuffled, seed, 0), sl_sobol_coordinate(shuffled, seed, 1));
}

#endif
