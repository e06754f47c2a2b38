// What every method's driver works with: the device, the scene on it, the film, the
// build options of the scene's kernel variant, and the pass loop's bookkeeping.
#pragma once

#include "accel/bvh.h"
#include "cl/program.h"
#include "render/device_scene.h"
#include "render/film.h"

#include <selmlt/render.h>

#include <chrono>
#include <memory>
#include <string>

namespace selmlt {

struct RenderSession {
  RenderSession(Scene& scene, const RenderSettings& settings, FilmLayers layers);

  // The program of a kernel file, built for this scene's features (cached).
  cl::Program Program(const std::string& file, const std::string& extra_options = "");
  // Renders the G-buffer of the first hits into film.
  void RenderGBuffer();
  RenderResult Result();

  Scene& scene;
  const RenderSettings& settings;
  DeviceContext dc;
  Bvh bvh;
  DeviceScene dscene;
  std::unique_ptr<DeviceFilm> film;
  std::string options;  // feature defines + sample source
  RenderStats stats;
  long spp_done = 0;
  size_t work_group_size = 64;
};

// Drives a loop of passes against the sample or time budget, prints the progress line,
// and honours the stop flag and checkpoints. `pass(first, count)` renders `count`
// samples per pixel starting at sample index `first`.
class PassLoop {
 public:
  PassLoop(RenderSession& session, const char* label);
  template <class F>
  void Run(F&& pass);

 private:
  bool Done() const;
  void Progress(bool final);
  bool tty_;
  RenderSession& s_;
  const char* label_;
  long target_spp_;
  double budget_;
  std::chrono::steady_clock::time_point start_, last_print_, last_checkpoint_;
};

double Seconds(std::chrono::steady_clock::time_point since);

template <class F>
void PassLoop::Run(F&& pass) {
  long per_pass = 1;
  start_ = last_print_ = last_checkpoint_ = std::chrono::steady_clock::now();
  while (!Done()) {
    long count = per_pass;
    if (target_spp_ > 0) count = std::min(count, target_spp_ - s_.spp_done);
    auto t0 = std::chrono::steady_clock::now();
    pass(s_.spp_done, count);
    double dt = Seconds(t0);
    s_.spp_done += count;
    s_.stats.render_seconds = Seconds(start_);
    // Size the next pass to the target launch length, and no longer than the time left.
    double per_sample = dt / double(count);
    double want = s_.settings.pass_seconds;
    if (budget_ > 0) want = std::min(want, std::max(0.0, budget_ - s_.stats.render_seconds));
    per_pass = std::clamp<long>(long(want / std::max(per_sample, 1e-9)), 1, 256);
    if (s_.settings.progress && Seconds(last_print_) > (tty_ ? 0.5 : 5.0)) {
      Progress(false);
      last_print_ = std::chrono::steady_clock::now();
    }
    if (s_.settings.checkpoint && s_.settings.checkpoint_seconds > 0 &&
        Seconds(last_checkpoint_) >= s_.settings.checkpoint_seconds) {
      s_.settings.checkpoint(s_.Result());
      last_checkpoint_ = std::chrono::steady_clock::now();
    }
    if (s_.settings.stop && s_.settings.stop->load()) {
      s_.stats.interrupted = true;
      break;
    }
  }
  s_.stats.render_seconds = Seconds(start_);
  if (s_.settings.progress) Progress(true);
}

// Runs `kernel` of program `file` in passes against the budget: one work item per pixel,
// with the scene, then `film` buffers, then (seed, first sample, samples) as arguments.
void RunSamplePasses(RenderSession& session, const std::string& file, const char* kernel,
                     std::initializer_list<const cl::Buffer*> film, const char* label);

// Method drivers (one file each in src/render/).
void RenderPathTracing(RenderSession& session);
void RenderLightTracing(RenderSession& session);
void RenderIbpt(RenderSession& session);

}  // namespace selmlt
