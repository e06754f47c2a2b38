/* Sample source: independent counter-based numbers (PT, LT, IBPT).
 *
 * u(stream, dim) = hash(path key, stream, dim), with the path key made from the seed,
 * the path index and the sample index. Nothing is stored: any decision of any path can
 * be recomputed, which makes renders deterministic for a seed. */
#ifndef SL_SOURCE_HASH_H
#define SL_SOURCE_HASH_H

typedef struct {
  uint key;
} SampleSource;

inline void sample_source_init(SampleSource* s, uint seed, uint path, uint sample) {
  s->key = sl_path_key(seed, path, sample);
}

inline float sample_1d(SampleSource* s, int stream, int dim) { return sl_hash_uniform(s->key, stream, dim); }

#endif
