// The film on the device: direct and indirect radiance sums (float4, w = sample count in
// `direct`) and the first-hit G-buffer. Read back at checkpoints only.
#pragma once

#include "cl/device.h"

#include <selmlt/image.h>
#include <selmlt/render.h>

namespace selmlt {

class DeviceFilm {
 public:
  DeviceFilm(DeviceContext& dc, int width, int height);
  void Clear();
  // Reads the sums back and divides by the per-pixel sample count.
  void ReadRadiance(Image* direct, Image* indirect) const;
  std::vector<GBufferTexel> ReadGBuffer() const;

  cl::Buffer direct, indirect, gbuffer;
  int width, height;
  size_t bytes = 0;

 private:
  DeviceContext& dc_;
};

}  // namespace selmlt
