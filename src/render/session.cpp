#include "render/session.h"

#include "scale/balance.h"
#include "scale/merge.h"

#include <cstdio>
#include <cstdlib>
#include <stdexcept>


namespace selmlt {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

RenderSession::RenderSession(Scene& sc, const RenderSettings& st, FilmLayers layers, const DeviceInfo& device,
                             const Bvh& b, Team t)
    : scene(sc),
      settings(st),
      team(std::move(t)),
      streams(MemberStreams(team.Index(), team.Size())),
      dc(device),
      allocated_at_start_(AllocatedBytes()),
      bvh(b) {
  auto t0 = std::chrono::steady_clock::now();
  dscene = UploadScene(dc, scene, bvh);
  film = std::make_unique<DeviceFilm>(dc, scene.camera.width, scene.camera.height, layers);
  // Unsafe math (reassociation, reciprocals, approximate functions) ran the Cornell box
  // about 1.25x faster on PoCL. Not -cl-fast-relaxed-math: it assumes finite math and
  // would fold away the isfinite() checks that keep NaN and Inf out of the film.
  options = KernelDefines(scene) + " -cl-mad-enable -cl-unsafe-math-optimizations";
  // Development knob: extra build options to try (e.g. -cl-unsafe-math-optimizations).
  if (const char* extra = std::getenv("SELMLT_CL_OPTIONS")) options += std::string(" ") + extra;
  // Development knob for bench/work_group_size.sh: the work-group size of every launch.
  if (const char* wg = std::getenv("SELMLT_WORK_GROUP_SIZE")) {
    const long n = std::strtol(wg, nullptr, 10);
    if (n < 1 || n > 1024 || (n & (n - 1)) != 0)
      throw std::invalid_argument(std::string("SELMLT_WORK_GROUP_SIZE=") + wg + ": a power of two from 1 to 1024");
    work_group_size = size_t(n);
  }
  stats.device = dc.info.Describe();
  stats.bvh_nodes = bvh.inner_nodes;  // bvh.nodes also holds the leaves' triangle blocks
  stats.bvh_depth = bvh.depth;
  stats.setup_seconds = Seconds(t0);
}

cl::Program RenderSession::Program(const std::string& file, const std::string& extra) {
  ProgramBuildStats ps;
  cl::Program p = BuildProgram(dc, file, options + " " + extra, &ps);
  stats.program_seconds += ps.seconds;
  stats.program_from_cache = ps.from_cache;
  return p;
}

void RenderSession::RenderGBuffer() {
  cl::Program p = Program("film/gbuffer.cl");
  cl::Kernel k(p, "gbuffer_render");
  int a = dscene.SetArgs(k);
  k.setArg(a, film->gbuffer);
  RunKernel(dc, k, size_t(film->width) * film->height, work_group_size, "gbuffer_render");
}

RenderResult RenderSession::Result() {
  RenderResult r;
  double pixels = double(film->width) * film->height;
  size_t bad = film->ReadRadiance(&r.direct, &r.indirect, mmlt_chains > 0 ? double(spp_done) / pixels : double(spp_done));
  for (int layer = 0; layer < 2; ++layer)
    if (splat_gain[layer] != 1.0)
      for (float& v : (layer == 0 ? r.direct : r.indirect).data) v = float(double(v) * splat_gain[layer]);
  r.gbuffer = film->ReadGBuffer();
  r.stats = stats;
  r.stats.device_bytes = AllocatedBytes() - allocated_at_start_;
  r.stats.nonfinite_film_values = bad;
  if (mmlt_chains > 0) {
    r.stats.spp = 0;
    r.stats.mmlt.mutations_per_chain = spp_done;
    double mutations = double(spp_done) * mmlt_effective_chains;
    r.stats.mmlt.mutations_per_pixel = mutations / pixels;
    double mutating = stats.render_seconds - stats.mmlt.bootstrap_seconds;
    r.stats.mmlt.mutations_per_second = mutating > 0 ? mutations / mutating : 0;
    r.stats.paths_per_second = r.stats.mmlt.mutations_per_second;
  } else {
    r.stats.spp = spp_done;
    r.stats.paths_per_second = stats.render_seconds > 0 ? pixels * double(spp_done) / stats.render_seconds : 0;
  }
  return r;
}

RenderResult RenderSession::JobResult() {
  RenderResult r = Result();
  r.stats.job.writes_outputs = true;
  if (!team.Shared()) {
    MergeStats(team, r.stats);
    return r;
  }
  // Meet first, so that the merge's time is its own, not the wait for the slowest member.
  std::vector<double> meet = {0.0};
  team.SumAll(meet);
  const auto t0 = std::chrono::steady_clock::now();
  const size_t bytes0 = team.BytesSent();
  const bool mmlt = settings.method == Method::kMmlt || settings.method == Method::kMis;
  if (mmlt)
    MergeMmlt(team, r.stats.mmlt, size_t(settings.max_depth) + 2, r.stats.mmlt.mutations_per_pixel, &r.direct,
              &r.indirect);
  else
    MergeImages(team, double(r.stats.spp), {&r.direct, &r.indirect});
  MergeStats(team, r.stats);
  r.stats.job.writes_outputs = team.Leader();
  r.stats.job.merge_bytes = team.BytesSent() - bytes0;
  r.stats.job.merge_seconds = Seconds(t0);
  return r;
}

SamplePasses::SamplePasses(RenderSession& s, const std::string& file, const char* name,
                           std::initializer_list<const cl::Buffer*> film)
    : s_(s), name_(name) {
  program_ = s.Program(file, SamplerDefine(s.settings.sampler));
  kernel_ = cl::Kernel(program_, name);
  int a = s.dscene.SetArgs(kernel_);
  for (const cl::Buffer* b : film) kernel_.setArg(a++, *b);
  kernel_.setArg(a++, cl_uint(s.settings.seed));
  first_arg_ = a;
  size_t pixels = size_t(s.film->width) * s.film->height;
  // Work-groups of 64: measured on PoCL (2 cores, Cornell box 256x256), letting the
  // runtime choose ran 0.41 M paths/s on one core; 64 ran 1.05 M paths/s on both.
  launches_.emplace(pixels, s.work_group_size, s.settings.pass_seconds);
}

void SamplePasses::SetSeed(uint32_t seed) { kernel_.setArg(first_arg_ - 1, cl_uint(seed)); }

void SamplePasses::Run(long first, long count) {
  // Sample indices from this member's stream base (scale/streams.h).
  if (uint64_t(first) + uint64_t(count) > s_.streams.size)
    throw std::invalid_argument("more samples per pixel than one device's share of the sample indices (" +
                                std::to_string(s_.streams.size) + ")");
  kernel_.setArg(first_arg_, cl_uint(s_.streams.base + uint64_t(first)));
  kernel_.setArg(first_arg_ + 1, cl_uint(count));
  launches_->Run(s_.dc, kernel_, name_, &s_.stats.launches, &s_.stats.longest_launch_seconds);
}

SamplePasses OmcSamplePasses(RenderSession& s, OmcMethod method) {
  DeviceFilm& f = *s.film;
  switch (method) {
    case OmcMethod::kPt: return SamplePasses(s, "pt.cl", "pt_render", {&f.direct, &f.indirect});
    case OmcMethod::kLt: return SamplePasses(s, "lt.cl", "lt_render", {&f.splat_direct, &f.splat_indirect});
    case OmcMethod::kIbpt:
      return SamplePasses(s, "ibpt.cl", "ibpt_render", {&f.direct, &f.indirect, &f.splat_direct, &f.splat_indirect});
    case OmcMethod::kAuto: break;  // chosen before any pass (selective.cpp)
  }
  throw std::invalid_argument("--omc auto has no sample kernel: pt, lt or ibpt");
}

void RunSamplePasses(RenderSession& s, OmcMethod method) {
  SamplePasses passes = OmcSamplePasses(s, method);
  PassLoop loop(s, OmcMethodName(method));
  loop.Run([&](long first, long count) { passes.Run(first, count); });
}

namespace {
PassPlan SamplesPerPixelPlan(const RenderSession& s) {
  PassPlan p;
  p.target = s.settings.spp;
  p.budget_seconds = s.settings.time_seconds;
  if (p.target <= 0 && p.budget_seconds <= 0) p.target = 16;
  p.work_per_count = double(s.film->width) * s.film->height;
  return p;
}
}  // namespace

PassLoop::PassLoop(RenderSession& s, const char* label) : PassLoop(s, label, SamplesPerPixelPlan(s)) {}

// Progress from the job's leader only (RunShared prints the job's totals).
PassLoop::PassLoop(RenderSession& s, const char* label, PassPlan plan)
    : s_(s), label_(label), plan_(plan), line_(s.settings.progress && (!s.team.Shared() || s.team.Leader())) {}

long PassLoop::NextPassSize(double seconds_per_count, double seconds_left) const {
  if (s_.settings.pass_size > 0) return s_.settings.pass_size;
  double want = s_.settings.pass_seconds;
  if (seconds_left > 0) want = std::min(want, seconds_left);
  return std::clamp<long>(long(want / std::max(seconds_per_count, 1e-9)), 1, plan_.max_per_pass);
}

bool PassLoop::Done() const {
  if (plan_.target > 0 && s_.spp_done >= plan_.target) return true;
  if (plan_.budget_seconds > 0 && s_.spp_done > 0 && s_.stats.render_seconds >= plan_.budget_seconds) return true;
  return false;
}

void PassLoop::Progress(bool final) {
  double el = s_.stats.render_seconds;
  double rate = el > 0 ? plan_.work_per_count * double(s_.spp_done) / el : 0;
  double remaining = 0;
  if (plan_.target > 0 && s_.spp_done > 0) remaining = el / double(s_.spp_done) * double(plan_.target - s_.spp_done);
  if (plan_.budget_seconds > 0) remaining = std::max(0.0, plan_.budget_seconds - el);
  PrintProgress(final, double(s_.spp_done) * plan_.shown_per_count, double(plan_.target) * plan_.shown_per_count, el,
                rate, remaining);
}

void PassLoop::PrintProgress(bool final, double shown_done, double shown_target, double el, double rate,
                             double remaining) {
  char done[64], tail[64];
  if (shown_target > 0)
    std::snprintf(done, sizeof done, "%.6g/%.6g", shown_done, shown_target);
  else
    std::snprintf(done, sizeof done, "%.6g", shown_done);
  std::snprintf(tail, sizeof tail, "%.2f M %s/s", rate / 1e6, plan_.rate_unit);
  std::string label = label_;
  if (s_.team.Shared()) label += " [" + std::to_string(s_.team.Size()) + " devices]";
  line_.Print(label + "  " + done + " " + plan_.unit + "  " + ElapsedRemaining(el, remaining) + "  " + tail, final);
}

}  // namespace selmlt

namespace selmlt {

// The pass loop of one member of a job of several. Before every pass the members
// exchange what they have done and what one pass of theirs can do; from the same
// numbers each decides the same thing: stop (target reached, the leader's clock past the
// budget, any stop flag), a merged checkpoint (the leader's clock), and how many counts
// each runs next (ShareOutPass). A member with nothing to do (no chains) takes part
// with no work.
void PassLoop::RunShared(const std::function<void(long, long)>& pass) {
  enum { kDoneWork, kWant, kPerCount, kShownDone, kStop, kElapsed, kTargetWork, kShownTarget, kBudget, kCheckpoint, kN };
  long per_pass = s_.settings.pass_size > 0 ? s_.settings.pass_size : 1;
  const double per_count = plan_.work_per_count;
  start_ = last_checkpoint_ = std::chrono::steady_clock::now();
  const bool checkpoints = s_.settings.checkpoint && s_.settings.checkpoint_seconds > 0;
  for (;;) {
    std::vector<double> mine(kN, 0.0);
    mine[kDoneWork] = per_count * double(s_.spp_done);
    mine[kWant] = per_count * double(per_pass);
    mine[kPerCount] = per_count;
    mine[kShownDone] = plan_.shown_per_count * double(s_.spp_done);
    mine[kStop] = s_.settings.stop && s_.settings.stop->load() ? 1.0 : 0.0;
    mine[kElapsed] = Seconds(start_);
    mine[kTargetWork] = per_count * double(plan_.target);
    mine[kShownTarget] = plan_.shown_per_count * double(plan_.target);
    mine[kBudget] = plan_.budget_seconds;
    mine[kCheckpoint] = checkpoints && Seconds(last_checkpoint_) >= s_.settings.checkpoint_seconds ? 1.0 : 0.0;
    const auto t_exchange = std::chrono::steady_clock::now();
    const std::vector<double> all = s_.team.Gather(mine);
    s_.stats.job.exchange_seconds += Seconds(t_exchange);
    ++s_.stats.job.exchanges;
    const int n = s_.team.Size();
    const double* lead = all.data() + size_t(s_.team.LeaderIndex()) * kN;
    double done = 0, shown = 0, target = lead[kTargetWork];
    bool stop = false;
    std::vector<double> want(static_cast<size_t>(n), 0.0), count_work(static_cast<size_t>(n), 0.0);
    for (int i = 0; i < n; ++i) {
      const double* m = all.data() + size_t(i) * kN;
      done += m[kDoneWork];
      shown += m[kShownDone];
      stop = stop || m[kStop] > 0;
      want[size_t(i)] = m[kWant];
      count_work[size_t(i)] = m[kPerCount];
      // Members with work to do hold the target (the leader may have none: no chains).
      if (target <= 0 && m[kTargetWork] > 0) target = m[kTargetWork];
    }
    s_.stats.render_seconds = Seconds(start_);
    const double el = lead[kElapsed];
    const double rate = el > 0 ? done / el : 0;
    if (line_.Due())
      PrintProgress(false, shown, lead[kShownTarget], el, rate,
                    lead[kBudget] > 0 ? std::max(0.0, lead[kBudget] - el) : target > done && done > 0 ? el * (target - done) / done : 0);
    // As one device: a checkpoint holds a pass (the leader's clock may pass the period
    // before the first, on a loaded machine); `done` is the job's, so all decide alike.
    if (lead[kCheckpoint] > 0 && done > 0) {
      RenderResult r = s_.JobResult();
      if (r.stats.job.writes_outputs) s_.settings.checkpoint(r);
      last_checkpoint_ = std::chrono::steady_clock::now();
    }
    // As one device: a stop ends the render after a pass, so the image holds samples.
    if (stop && done > 0) {
      s_.stats.interrupted = true;
      break;
    }
    if (target > 0 && done >= target) break;
    if (lead[kBudget] > 0 && done > 0 && el >= lead[kBudget]) break;
    const std::vector<long> counts = ShareOutPass(want, count_work, target > 0 ? target - done : 0.0);
    long total = 0;
    for (long c : counts) total += c;
    if (total == 0) break;  // no member has anything to do
    const long count = counts[size_t(s_.team.Index())];
    if (count <= 0) continue;
    auto t0 = std::chrono::steady_clock::now();
    pass(s_.spp_done, count);
    const double dt = Seconds(t0);
    s_.spp_done += count;
    per_pass = NextPassSize(dt / double(count), lead[kBudget] > 0 ? std::max(1e-9, lead[kBudget] - el) : 0.0);
  }
  s_.stats.render_seconds = Seconds(start_);
  if (s_.settings.progress) {
    // The final line, from the job's totals (every member takes part in the exchange).
    std::vector<double> mine = {plan_.shown_per_count * double(s_.spp_done), per_count * double(s_.spp_done),
                                s_.stats.render_seconds, plan_.shown_per_count * double(plan_.target)};
    const std::vector<double> all = s_.team.Gather(mine);
    double shown = 0, done = 0, el = 0, target = 0;
    for (int i = 0; i < s_.team.Size(); ++i) {
      shown += all[size_t(i) * 4];
      done += all[size_t(i) * 4 + 1];
      el = std::max(el, all[size_t(i) * 4 + 2]);
      target = std::max(target, all[size_t(i) * 4 + 3]);
    }
    PrintProgress(true, shown, target, el, el > 0 ? done / el : 0, 0);
  }
}

}  // namespace selmlt
