/* Sample source: a Markov chain's primary-sample-space vector (MMLT), mutated lazily.
 *
 * Every coordinate the path code reads is brought up to the current iteration only when
 * it is read (pbrt-v3's lazy scheme): a coordinate last touched before the chain's last
 * accepted large step is first redrawn as the uniform number that step gave it; then a
 * large step replaces it with a fresh uniform, and a small step adds the n small steps
 * it missed, n = the iterations since it was last current (pss_small_steps), wrapped
 * onto [0,1). The value
 * before this iteration is backed up, so a rejection restores every coordinate touched
 * (pss_restore) and the chain is exactly where it was.
 *
 * The clock is the count of *accepted* mutations: this is then exactly the chain in which
 * every coordinate is perturbed at every proposal, and the perturbations of rejected
 * proposals are undone (a coordinate the path does not read cannot change the
 * acceptance). Counting every proposal instead makes the step of a coordinate depend on
 * how long the chain was stuck, which biases the image (by 2 % in corners of the Cornell
 * box, measured). The numbers are keyed by the proposal count, which never repeats.
 *
 * The numbers a mutation needs are counter-based (a hash of the chain key, the iteration
 * and the coordinate index), so nothing but the coordinates is stored. At iteration 0 (a
 * chain's start) reads return the stored values unchanged: the start state is the
 * bootstrap path the host picked, replayed from the same hash numbers. */
#ifndef SL_SOURCE_PSS_H
#define SL_SOURCE_PSS_H

/* Purposes of the mutation numbers (the "stream" argument of sl_hash_uniform), apart
 * from the path streams. */
#define SL_PSS_CATCH_UP 8
#define SL_PSS_LARGE 9
#define SL_PSS_NORMAL_A 10
#define SL_PSS_NORMAL_B 11
#define SL_PSS_CONTROL 12 /* per iteration: dim 0 large step or not, dim 1 acceptance */
#define SL_PSS_STEP 16    /* 16..23: the small steps composed in one read */

typedef struct {
  __global PssCoord* x; /* this chain's coordinates: x[(stream * stride + dim) * step] */
  int stride;
  int step;             /* MmltChain.coord_step */
  uint iteration;       /* the clock: accepted mutations + 1 while proposing (0 = replay) */
  uint last_large;      /* the clock at the chain's last accepted large step */
  int large;            /* this iteration is a large step */
  float sigma;          /* largest small step (pss_small_steps) */
  uint iter_key;        /* hash key of this proposal's numbers */
  uint catch_key;       /* hash key of the last accepted large step's numbers */
} SampleSource;

inline uint pss_proposal_key(uint chain_key, uint proposal) { return sl_path_key(chain_key, proposal, 0x5bd1e995u); }

/* `proposal` numbers the proposals of the chain (1, 2, ...), `large_proposal` the one
 * that made its last accepted large step. */
inline void pss_source_init(SampleSource* s, __global PssCoord* x, int stride, int step, uint chain_key,
                            uint iteration, uint proposal, uint last_large, uint large_proposal, int large,
                            float sigma) {
  s->x = x;
  s->stride = stride;
  s->step = step;
  s->iteration = iteration;
  s->last_large = last_large;
  s->large = large;
  s->sigma = sigma;
  s->iter_key = pss_proposal_key(chain_key, proposal);
  s->catch_key = pss_proposal_key(chain_key, large_proposal);
}

/* Standard normal number from two hash uniforms (Box-Muller). */
inline float pss_normal(uint key, int index) {
  float u1 = fmax(sl_hash_uniform(key, SL_PSS_NORMAL_A, index), 1e-7f);
  float u2 = sl_hash_uniform(key, SL_PSS_NORMAL_B, index);
  return sqrt(-2.0f * log(u1)) * cos(2.0f * SL_PI * u2);
}

/* The sum of n small steps of a coordinate. One step is Kelemen et al.'s (2002): a random
 * sign times a size log-uniform between s_max / 16 and s_max, so that most steps explore
 * close by and some go further. Up to 8 steps are drawn one by one; more are a Gaussian of
 * the same variance (the sum of many independent steps; one step's RMS is
 * s_max sqrt((1 - 1/256) / (2 ln 16)) = 0.4244 s_max). Measured on the Cornell box at
 * equal time against one Gaussian of width 0.01 (pbrt-v3's): 23 % lower relMSE, and 27 %
 * more mutations per second (an exp instead of Box-Muller's log, sqrt and cos). */
inline float pss_small_steps(uint key, int index, uint n, float s_max) {
  if (n > 8u) return 0.4244f * s_max * sqrt((float)n) * pss_normal(key, index);
  float d = 0.0f;
  for (uint k = 0; k < n; ++k) {
    float r = sl_hash_uniform(key, SL_PSS_STEP + (int)k, index);
    float size = s_max * exp(-2.7725887f * (r < 0.5f ? 2.0f * r : 2.0f * r - 1.0f)); /* ln 16 */
    d += r < 0.5f ? -size : size;
  }
  return d;
}

inline float sample_1d(SampleSource* s, int stream, int dim) {
  if (dim >= s->stride) return 0.5f; /* beyond the chain's length: never read by its paths */
  int index = stream * s->stride + dim;
  __global PssCoord* c = &s->x[index * s->step];
  uint lm = c->last_mod;
  if (lm == s->iteration) return c->value;
  float v = c->value;
  if (lm < s->last_large) {
    v = sl_hash_uniform(s->catch_key, SL_PSS_LARGE, index);
    lm = s->last_large;
  }
  c->backup = v;
  c->backup_mod = lm;
  if (s->large) {
    v = sl_hash_uniform(s->iter_key, SL_PSS_LARGE, index);
  } else {
    v += pss_small_steps(s->iter_key, index, s->iteration - lm, s->sigma);
    v -= floor(v);
    v = fmin(v, 0x1.fffffep-1f); /* v - floor(v) of a tiny negative v rounds to 1 */
  }
  c->value = v;
  c->last_mod = s->iteration;
  return v;
}

/* After a rejection: every coordinate this iteration touched goes back. */
inline void pss_restore(SampleSource* s) {
  int n = SL_NUM_STREAMS * s->stride;
  for (int i = 0; i < n; ++i) {
    __global PssCoord* c = &s->x[i * s->step];
    if (c->last_mod == s->iteration) {
      c->value = c->backup;
      c->last_mod = c->backup_mod;
    }
  }
}

#endif
