/* Writes sizeof of every device struct, then offsetof of every member, in the order of
 * kernels/tests/layout_fields.h; tests/unit/test_layout.cpp compares with the host. */
#include "selmlt/device_types.h"
#include "tests/layout_fields.h"

__kernel void layout_probe(__global uint* out) {
  int i = 0;
#define SL_SIZE(T) out[i++] = (uint)sizeof(T);
#define SL_FIELD(T, f) out[i++] = (uint)__builtin_offsetof(T, f);
  SL_LAYOUT_STRUCTS(SL_SIZE)
  SL_LAYOUT_FIELDS(SL_FIELD)
}
