// Rendering a loaded scene: the settings every method shares, and what a render returns.
#pragma once

#include <selmlt/device_types.h>
#include <selmlt/image.h>
#include <selmlt/scene.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace selmlt {

struct RenderSettings {
  std::string method = "pt";  // one of MethodNames(): pt, lt, ibpt
  long spp = 0;               // samples per pixel; 0 with time = 0 means 16
  double time_seconds = 0;    // wall-clock budget for the sampling passes; 0 = none
  int max_depth = 64;         // pbrt-v4 maxdepth: scattering events (1 = direct light only)
  int rr_depth = 2;           // Russian roulette from this many bounces on
  uint32_t seed = 0;
  std::string device;         // index or name ("" = SELMLT_DEVICE or the default)
  bool progress = true;       // progress line on stderr
  double pass_seconds = 0.2;  // target length of one kernel launch (keeps GPU watchdogs away)
  const std::atomic<bool>* stop = nullptr;  // set (e.g. by SIGINT) to end after the current pass
  // Called at checkpoints with the film so far (for --checkpoint); may be empty.
  std::function<void(const struct RenderResult&)> checkpoint;
  double checkpoint_seconds = 0;
};

struct RenderStats {
  long spp = 0;                // samples per pixel done
  double render_seconds = 0;   // sampling passes only
  double setup_seconds = 0;    // BVH, upload, program build
  bool program_from_cache = false;
  double program_seconds = 0;
  double paths_per_second = 0;
  bool interrupted = false;
  std::string device;          // device description
  size_t device_bytes = 0;     // device memory the render allocated
  int bvh_nodes = 0, bvh_depth = 0;
  // Light tracing only: pixels whose first hit is a delta surface (mirror, smooth glass),
  // or that see the environment, which no light path can reach; they stay black
  // (G-buffer flags SL_GB_DELTA_CAMERA_VERTEX, SL_GB_MISS).
  long unreachable_pixels = 0;
  // Non-finite sums found in the film at read-back (written to the image as 0). The
  // kernels drop invalid contributions, so this is 0 unless something is wrong.
  size_t nonfinite_film_values = 0;
};

struct RenderResult {
  Image direct;    // radiance per pixel, direct light (emitter seen, or eye -> surface -> light)
  Image indirect;  // every longer path
  std::vector<GBufferTexel> gbuffer;  // first hit through each pixel centre
  RenderStats stats;
  Image Combined() const;  // direct + indirect
};

// The methods Render() accepts.
std::vector<std::string> MethodNames();

// Renders `scene` (which it may reorder into BVH order). Throws DeviceError on device
// failures and std::invalid_argument on bad settings.
RenderResult Render(Scene& scene, const RenderSettings& settings);

}  // namespace selmlt
