#include "render/film.h"

#include "cl/device_calls.h"

#include <cmath>

namespace selmlt {

DeviceFilm::DeviceFilm(DeviceContext& dc, int w, int h, FilmLayers l) : width(w), height(h), layers(l), dc_(dc) {
  size_t n = size_t(w) * h;
  const std::string size = " (" + std::to_string(w) + "x" + std::to_string(h) + ")";
  auto make = [&](size_t bytes_wanted, const char* what) {
    bytes += bytes_wanted;
    return AllocateBuffer(dc, CL_MEM_READ_WRITE, bytes_wanted, std::string("the film's ") + what + size);
  };
  if (layers.camera) {
    direct = make(n * sizeof(sl_float4), "direct layer");
    indirect = make(n * sizeof(sl_float4), "indirect layer");
  }
  if (layers.splat) {
    splat_direct = make(n * sizeof(sl_float4), "direct splat layer");
    splat_indirect = make(n * sizeof(sl_float4), "indirect splat layer");
  }
  if (layers.gbuffer) gbuffer = make(n * sizeof(GBufferTexel), "G-buffer");
  Clear();
}

void DeviceFilm::Clear() {
  size_t n = size_t(width) * height;
  sl_float4 zero{0, 0, 0, 0};
  for (cl::Buffer* b : {&direct, &indirect, &splat_direct, &splat_indirect})
    if ((*b)()) dc_.queue.enqueueFillBuffer(*b, zero, 0, n * sizeof(sl_float4));
  dc_.queue.finish();
}

size_t DeviceFilm::ReadRadiance(Image* d, Image* i, double splat_divisor, FilmPart part) const {
  size_t n = size_t(width) * height;
  *d = Image(width, height, 3);
  *i = Image(width, height, 3);
  std::vector<sl_float4> a(n), b(n);
  size_t bad = 0;
  // Non-finite sums (which the kernels should never produce) read as 0: no NaN or Inf
  // leaves the film.
  auto add = [&](const cl::Buffer& db, const cl::Buffer& ib, bool per_pixel_count) {
    dc_.queue.enqueueReadBuffer(db, CL_TRUE, 0, n * sizeof(sl_float4), a.data());
    dc_.queue.enqueueReadBuffer(ib, CL_TRUE, 0, n * sizeof(sl_float4), b.data());
    for (size_t p = 0; p < n; ++p) {
      float count = per_pixel_count ? a[p].w : float(splat_divisor);
      float inv = count > 0 ? 1.0f / count : 0.0f;
      float dv[3] = {a[p].x, a[p].y, a[p].z}, iv[3] = {b[p].x, b[p].y, b[p].z};
      for (int c = 0; c < 3; ++c) {
        float x = dv[c] * inv, y = iv[c] * inv;
        bad += !std::isfinite(x) + !std::isfinite(y);
        d->data[p * 3 + c] += std::isfinite(x) ? x : 0.0f;
        i->data[p * 3 + c] += std::isfinite(y) ? y : 0.0f;
      }
    }
  };
  if (layers.camera && part != FilmPart::kSplat) add(direct, indirect, true);
  if (layers.splat && part != FilmPart::kCamera) add(splat_direct, splat_indirect, false);
  return bad;
}

std::vector<GBufferTexel> DeviceFilm::ReadGBuffer() const {
  std::vector<GBufferTexel> g(size_t(width) * height);
  if (!layers.gbuffer) return g;
  dc_.queue.enqueueReadBuffer(gbuffer, CL_TRUE, 0, g.size() * sizeof(GBufferTexel), g.data());
  return g;
}

}  // namespace selmlt
