/* The steps camera_path_trace and light_path_trace are cut into (so that the wavefront
 * kernels, kernels/wavefront/, can run them one per kernel) are inlined into the
 * megakernels' loops, which then compile as the single loop bodies they were before the
 * cut: PoCL's inliner left camera_path_arrive/nee/scatter as calls, with the path state
 * passed through memory, and bsdf_lobe_probs no longer inlined into them. */
#ifndef SL_PATH_STEP_H
#define SL_PATH_STEP_H

#define SL_PATH_STEP inline __attribute__((always_inline))

#endif
