// The film on the device, holding only what the method writes:
//  - camera sums (float4; direct.w = sample count of the pixel), written by the work item
//    that owns the pixel (path tracing, IBPT's camera strategies);
//  - splat sums (float4), added atomically from anywhere (light tracing, IBPT's light
//    strategy), one light path per pixel sample, so divided by the samples per pixel;
//  - the first-hit G-buffer.
// Read back at checkpoints only.
#pragma once

#include "cl/device.h"

#include <selmlt/image.h>
#include <selmlt/render.h>

namespace selmlt {

// Which sums ReadRadiance returns: IBPT's camera strategies and its light strategy apart
// tell where light sub-paths carry the light (omc_choice.h).
enum class FilmPart { kAll, kCamera, kSplat };

struct FilmLayers {
  bool camera = true;
  bool splat = false;
  bool gbuffer = true;
};

class DeviceFilm {
 public:
  DeviceFilm(DeviceContext& dc, int width, int height, FilmLayers layers);
  void Clear();
  // Reads the sums back and normalises them: camera sums by their per-pixel count,
  // splat sums by `splat_divisor` (the light paths per pixel; for MMLT the mutations
  // per chain over the pixel count).
  // Returns how many non-finite sums it found (and read as 0): the kernels drop every
  // invalid contribution, so anything but 0 is a bug the tests look for.
  size_t ReadRadiance(Image* direct, Image* indirect, double splat_divisor, FilmPart part = FilmPart::kAll) const;
  std::vector<GBufferTexel> ReadGBuffer() const;

  cl::Buffer direct, indirect;              // camera sums (if layers.camera)
  cl::Buffer splat_direct, splat_indirect;  // splat sums (if layers.splat)
  cl::Buffer gbuffer;
  int width, height;
  FilmLayers layers;
  size_t bytes = 0;

 private:
  DeviceContext& dc_;
};

}  // namespace selmlt
