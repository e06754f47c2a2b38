// What every method's driver works with: the device, the scene on it, the film, the
// build options of the scene's kernel variant, and the pass loop's bookkeeping.
#pragma once

#include "accel/bvh.h"
#include "cl/device_calls.h"
#include "cl/program.h"
#include "render/device_scene.h"
#include "render/film.h"
#include "render/progress.h"
#include "scale/streams.h"
#include "scale/team.h"

#include <selmlt/render.h>

#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>

namespace selmlt {

struct RenderSession {
  // One member of the job `team` on `device`, over the scene's BVH (built once for all).
  RenderSession(Scene& scene, const RenderSettings& settings, FilmLayers layers, const DeviceInfo& device,
                const Bvh& bvh, Team team = Team());

  // The program of a kernel file, built for this scene's features (cached).
  cl::Program Program(const std::string& file, const std::string& extra_options = "");
  // Renders the G-buffer of the first hits into film.
  void RenderGBuffer();
  // This member's film so far, normalised by its own work.
  RenderResult Result();
  // The job's film so far: this member's merged with the others' (src/scale/merge.h). A
  // collective; the same as Result() for a job of one. Not for the selective method,
  // which merges its two films itself.
  RenderResult JobResult();

  Scene& scene;
  const RenderSettings& settings;
  Team team;
  StreamRange streams;  // this member's sample, path and chain indices
  DeviceContext dc;
  size_t allocated_at_start_ = 0;  // AllocatedBytes() before this render's first buffer
  const Bvh& bvh;
  DeviceScene dscene;
  std::unique_ptr<DeviceFilm> film;
  std::string options;  // feature defines + sample source
  RenderStats stats;
  long spp_done = 0;  // samples per pixel done (MMLT: mutations per chain)
  size_t work_group_size = 64;
  // MMLT: the chain population's size; the splat film is then normalised by
  // mutations per chain / pixels rather than by samples per pixel.
  long mmlt_chains = 0;
  double mmlt_effective_chains = 0;  // weighted by their duty cycles (mutations per pass / count)
  // Factors on the direct and indirect splat layers at read-back (MMLT: passes splat
  // with the normalisation known before them; this brings each layer to the latest).
  double splat_gain[2] = {1.0, 1.0};
};

// What a pass loop counts. Samples per pixel by default; MMLT counts mutations per chain
// and shows mutations per pixel.
struct PassPlan {
  long target = 0;             // counts to do (0: until the time budget)
  double budget_seconds = 0;   // 0: until the target
  double work_per_count = 1;   // paths (or mutations) one count stands for, for the rate
  double shown_per_count = 1;  // what one count is in the progress line's unit
  const char* unit = "spp";
  const char* rate_unit = "paths";
  long max_per_pass = 256;
};

// Drives a loop of passes against the sample or time budget, prints the progress line,
// and honours the stop flag and checkpoints. `pass(first, count)` renders `count`
// samples per pixel starting at sample index `first`.
class PassLoop {
 public:
  PassLoop(RenderSession& session, const char* label);  // samples per pixel, from the settings
  PassLoop(RenderSession& session, const char* label, PassPlan plan);
  template <class F>
  void Run(F&& pass);

 private:
  // The job's passes in step with the other members (scale/balance.h).
  void RunShared(const std::function<void(long, long)>& pass);
  bool Done() const;
  // The next pass's counts: settings.pass_size, or as many as fit in pass_seconds (and in
  // `seconds_left` when > 0) at `seconds_per_count`.
  long NextPassSize(double seconds_per_count, double seconds_left) const;
  void Progress(bool final);
  void PrintProgress(bool final, double done, double target, double elapsed, double rate, double remaining);
  RenderSession& s_;
  const char* label_;
  PassPlan plan_;
  ProgressLine line_;
  std::chrono::steady_clock::time_point start_, last_checkpoint_;
};

double Seconds(std::chrono::steady_clock::time_point since);

template <class F>
void PassLoop::Run(F&& pass) {
  if (s_.team.Shared()) return RunShared(pass);
  long per_pass = s_.settings.pass_size > 0 ? s_.settings.pass_size : 1;
  start_ = last_checkpoint_ = std::chrono::steady_clock::now();
  while (!Done()) {
    long count = per_pass;
    if (plan_.target > 0) count = std::min(count, plan_.target - s_.spp_done);
    auto t0 = std::chrono::steady_clock::now();
    pass(s_.spp_done, count);
    double dt = Seconds(t0);
    s_.spp_done += count;
    s_.stats.render_seconds = Seconds(start_);
    per_pass = NextPassSize(dt / double(count), plan_.budget_seconds > 0
                                                    ? std::max(1e-9, plan_.budget_seconds - s_.stats.render_seconds)
                                                    : 0.0);
    if (line_.Due()) Progress(false);
    if (s_.settings.checkpoint && s_.settings.checkpoint_seconds > 0 &&
        Seconds(last_checkpoint_) >= s_.settings.checkpoint_seconds) {
      {
        RenderResult r = s_.JobResult();
        if (r.stats.job.writes_outputs) s_.settings.checkpoint(r);
      }
      last_checkpoint_ = std::chrono::steady_clock::now();
    }
    if (s_.settings.stop && s_.settings.stop->load()) {
      s_.stats.interrupted = true;
      break;
    }
  }
  s_.stats.render_seconds = Seconds(start_);
  if (line_.On()) Progress(true);
}

// One sample kernel of an OMC method (pt, lt, ibpt), set up once: one work item per
// pixel, with the scene, then `film` buffers, then (seed, first sample, samples) as
// arguments. Run(first, count) renders samples first .. first + count - 1 of every pixel.
class SamplePasses {
 public:
  SamplePasses(RenderSession& session, const std::string& file, const char* kernel,
               std::initializer_list<const cl::Buffer*> film);
  void Run(long first, long count);
  // The seed of the passes from now on (the settings' at first): another seed is an
  // independent estimate (--omc auto's trials).
  void SetSeed(uint32_t seed);

 private:
  RenderSession& s_;
  std::string name_;
  cl::Program program_;
  cl::Kernel kernel_;
  int first_arg_ = 0;
  std::optional<BoundedLaunches> launches_;  // over the pixels
};

// The sample kernel and film buffers of the OMC method `method` (pt, lt or ibpt).
SamplePasses OmcSamplePasses(RenderSession& session, OmcMethod method);

// Runs the OMC method `method` in passes against the budget (see SamplePasses).
void RunSamplePasses(RenderSession& session, OmcMethod method);

// Method drivers (one file each in src/render/).
RenderResult RenderPathTracing(RenderSession& session);
RenderResult RenderLightTracing(RenderSession& session);
RenderResult RenderIbpt(RenderSession& session);
RenderResult RenderMmlt(RenderSession& session);  // also --method mis
RenderResult RenderSelective(RenderSession& session);

}  // namespace selmlt
