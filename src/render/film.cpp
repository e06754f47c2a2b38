#include "render/film.h"

#include <cmath>

namespace selmlt {

DeviceFilm::DeviceFilm(DeviceContext& dc, int w, int h) : width(w), height(h), dc_(dc) {
  size_t n = size_t(w) * h;
  try {
    direct = cl::Buffer(dc.context, CL_MEM_READ_WRITE, n * sizeof(sl_float4));
    indirect = cl::Buffer(dc.context, CL_MEM_READ_WRITE, n * sizeof(sl_float4));
    gbuffer = cl::Buffer(dc.context, CL_MEM_READ_WRITE, n * sizeof(GBufferTexel));
  } catch (const cl::Error& e) {
    throw ClFailure("allocating the film (" + std::to_string(w) + "x" + std::to_string(h) + ")", e);
  }
  bytes = n * (2 * sizeof(sl_float4) + sizeof(GBufferTexel));
  Clear();
}

void DeviceFilm::Clear() {
  size_t n = size_t(width) * height;
  sl_float4 zero{0, 0, 0, 0};
  dc_.queue.enqueueFillBuffer(direct, zero, 0, n * sizeof(sl_float4));
  dc_.queue.enqueueFillBuffer(indirect, zero, 0, n * sizeof(sl_float4));
  dc_.queue.finish();
}

void DeviceFilm::ReadRadiance(Image* d, Image* i) const {
  size_t n = size_t(width) * height;
  std::vector<sl_float4> a(n), b(n);
  dc_.queue.enqueueReadBuffer(direct, CL_TRUE, 0, n * sizeof(sl_float4), a.data());
  dc_.queue.enqueueReadBuffer(indirect, CL_TRUE, 0, n * sizeof(sl_float4), b.data());
  *d = Image(width, height, 3);
  *i = Image(width, height, 3);
  for (size_t p = 0; p < n; ++p) {
    float inv = a[p].w > 0 ? 1.0f / a[p].w : 0.0f;
    float dv[3] = {a[p].x, a[p].y, a[p].z}, iv[3] = {b[p].x, b[p].y, b[p].z};
    for (int c = 0; c < 3; ++c) {
      d->data[p * 3 + c] = std::isfinite(dv[c]) ? dv[c] * inv : 0.0f;
      i->data[p * 3 + c] = std::isfinite(iv[c]) ? iv[c] * inv : 0.0f;
    }
  }
}

std::vector<GBufferTexel> DeviceFilm::ReadGBuffer() const {
  std::vector<GBufferTexel> g(size_t(width) * height);
  dc_.queue.enqueueReadBuffer(gbuffer, CL_TRUE, 0, g.size() * sizeof(GBufferTexel), g.data());
  return g;
}

}  // namespace selmlt
