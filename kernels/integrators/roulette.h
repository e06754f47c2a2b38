/* Russian roulette of camera and light sub-paths: from rr_depth on, a path of throughput
 * beta goes on with probability min(1, gain x max(beta)) and then carries beta divided by
 * it, so every estimate keeps its mean (the convergence tests hold it to that).
 *
 * Gain 1 is the classic rule: after each rescaling max(beta) is 1 again, so a surface of
 * albedo a ends the path with probability 1 - a at every bounce, and the 1/survival weights
 * add much variance. A gain g lets a path go on surely while max(beta) >= 1/g and thins it in
 * proportion below that: longer paths, dearer samples, far less variance. Each gain is the
 * one measured best at equal time over the bench scenes (efficiency 1 / (variance x
 * seconds)): bench/RESULTS.md, "Russian roulette's gain". */
#ifndef SL_ROULETTE_H
#define SL_ROULETTE_H

#define SL_ROULETTE_GAIN_PT 4.0f           /* PT's camera paths */
#define SL_ROULETTE_GAIN_BIDIR_CAMERA 2.0f /* IBPT's camera sub-paths (MMLT plays none) */
#define SL_ROULETTE_GAIN_LIGHT 2.0f        /* light sub-paths: LT's and IBPT's */

/* The probability that a sub-path of throughput `beta` ends here: 1 - survival. Written as
 * a kill probability so that with gain 1 the numbers are those of the classic rule. */
inline float roulette_end_probability(float3 beta, float gain) { return fmax(0.0f, 1.0f - gain * max3(beta)); }

#endif
