/* Not a real program: includes every kernel header with every feature so that a test can
 * check that all variants compile. */
#include "common/prelude.h"
#include "integrators/camera_path.h"
#include "integrators/light_path.h"
#include "integrators/mmlt_path.h"
__kernel void compile_all_probe(__global float* out) { out[0] = 0.0f; }
