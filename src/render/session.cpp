#include "render/session.h"

#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include <unistd.h>

namespace selmlt {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

RenderSession::RenderSession(Scene& sc, const RenderSettings& st, FilmLayers layers)
    : scene(sc), settings(st), dc(ChooseDevice(st.device)), allocated_at_start_(AllocatedBytes()) {
  auto t0 = std::chrono::steady_clock::now();
  scene.globals.max_depth = settings.max_depth;
  scene.globals.rr_depth = settings.rr_depth;
  bvh = BuildBvh(scene.triangles);
  ApplyBvhOrder(scene, bvh);
  dscene = UploadScene(dc, scene, bvh);
  film = std::make_unique<DeviceFilm>(dc, scene.camera.width, scene.camera.height, layers);
  // Unsafe math (reassociation, reciprocals, approximate functions) ran the Cornell box
  // about 1.25x faster on PoCL. Not -cl-fast-relaxed-math: it assumes finite math and
  // would fold away the isfinite() checks that keep NaN and Inf out of the film.
  options = FeatureDefines(scene.features) + " -cl-mad-enable -cl-unsafe-math-optimizations";
  // Development knob: extra build options to try (e.g. -cl-unsafe-math-optimizations).
  if (const char* extra = std::getenv("SELMLT_CL_OPTIONS")) options += std::string(" ") + extra;
  stats.device = dc.info.Describe();
  stats.bvh_nodes = int(bvh.nodes.size());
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

SamplePasses::SamplePasses(RenderSession& s, const std::string& file, const char* name,
                           std::initializer_list<const cl::Buffer*> film)
    : s_(s), name_(name) {
  program_ = s.Program(file, "-DSL_SOURCE_HASH");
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

void SamplePasses::Run(long first, long count) {
  kernel_.setArg(first_arg_, cl_uint(first));
  kernel_.setArg(first_arg_ + 1, cl_uint(count));
  launches_->Run(s_.dc, kernel_, name_, &s_.stats.launches, &s_.stats.longest_launch_seconds);
}

SamplePasses OmcSamplePasses(RenderSession& s, const std::string& method) {
  DeviceFilm& f = *s.film;
  if (method == "pt") return SamplePasses(s, "pt.cl", "pt_render", {&f.direct, &f.indirect});
  if (method == "lt") return SamplePasses(s, "lt.cl", "lt_render", {&f.splat_direct, &f.splat_indirect});
  if (method == "ibpt")
    return SamplePasses(s, "ibpt.cl", "ibpt_render", {&f.direct, &f.indirect, &f.splat_direct, &f.splat_indirect});
  throw std::invalid_argument("not an OMC method: '" + method + "' (pt, lt or ibpt)");
}

void RunSamplePasses(RenderSession& s, const std::string& method) {
  SamplePasses passes = OmcSamplePasses(s, method);
  PassLoop loop(s, method.c_str());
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

PassLoop::PassLoop(RenderSession& s, const char* label, PassPlan plan) : s_(s), label_(label), plan_(plan) {
  tty_ = ::isatty(2);
}

bool PassLoop::Done() const {
  if (plan_.target > 0 && s_.spp_done >= plan_.target) return true;
  if (plan_.budget_seconds > 0 && s_.spp_done > 0 && s_.stats.render_seconds >= plan_.budget_seconds) return true;
  return false;
}

void PassLoop::Progress(bool final) {
  double el = s_.stats.render_seconds;
  double rate = el > 0 ? plan_.work_per_count * double(s_.spp_done) / el / 1e6 : 0;
  double remaining = 0;
  if (plan_.target > 0 && s_.spp_done > 0) remaining = el / double(s_.spp_done) * double(plan_.target - s_.spp_done);
  if (plan_.budget_seconds > 0) remaining = std::max(0.0, plan_.budget_seconds - el);
  char done[64];
  if (plan_.target > 0)
    std::snprintf(done, sizeof done, "%.6g/%.6g", double(s_.spp_done) * plan_.shown_per_count,
                  double(plan_.target) * plan_.shown_per_count);
  else
    std::snprintf(done, sizeof done, "%.6g", double(s_.spp_done) * plan_.shown_per_count);
  std::fprintf(stderr, "%s%s  %s %s  elapsed %.1f s  remaining %.1f s  %.2f M %s/s   ", tty_ ? "\r" : "", label_, done,
               plan_.unit, el, remaining, rate, plan_.rate_unit);
  // On a terminal the line is rewritten in place; in a log, one line per report.
  if (final || !tty_) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

}  // namespace selmlt
