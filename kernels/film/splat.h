/* Splatting to arbitrary pixels (light tracing, the light strategy of IBPT): many work
 * items may add to the same pixel at once. OpenCL 1.2 has no float atomics, so the add
 * is a compare-and-swap loop on the float's bits. */
#ifndef SL_SPLAT_H
#define SL_SPLAT_H

inline void atomic_add_float(volatile __global float* addr, float v) {
  volatile __global uint* bits = (volatile __global uint*)addr;
  uint old = *bits;
  for (;;) {
    uint want = as_uint(as_float(old) + v);
    uint seen = atomic_cmpxchg(bits, old, want);
    if (seen == old) return;
    old = seen;
  }
}

/* Adds c to the RGB of pixel `pixel` of a float4 film. */
inline void splat_add(__global float4* film, int pixel, float3 c) {
  volatile __global float* f = (volatile __global float*)(film + pixel);
  if (c.x != 0.0f) atomic_add_float(f + 0, c.x);
  if (c.y != 0.0f) atomic_add_float(f + 1, c.y);
  if (c.z != 0.0f) atomic_add_float(f + 2, c.z);
}

#endif
