#include <selmlt/render.h>

#include "render/session.h"
#include "render/wavefront.h"
#include "scale/merge.h"
#include "scale/team.h"

#include <chrono>
#include <exception>
#include <stdexcept>
#include <thread>

namespace selmlt {

namespace {

struct MethodDriver {
  FilmLayers layers;  // only what the method writes is allocated
  RenderResult (*render)(RenderSession&);
  bool light_paths_only;  // cannot reach pixels that see a delta surface first
};

MethodDriver DriverOf(Method m) {
  switch (m) {
    case Method::kPt: return {{true, false}, RenderPathTracing, false};
    case Method::kLt: return {{false, true}, RenderLightTracing, true};
    case Method::kIbpt: return {{true, true}, RenderIbpt, false};
    case Method::kMmlt:
    case Method::kMis: return {{false, true}, RenderMmlt, false};
    case Method::kSelective: return {{true, true}, RenderSelective, false};  // the OMC film of --omc ibpt (lt, pt: below)
  }
  throw std::invalid_argument("unknown method " + std::to_string(int(m)));
}

}  // namespace

const char* SamplerName(Sampler s) { return s == Sampler::kSobol ? "sobol" : "hash"; }

const char* SamplerDefine(Sampler s) { return s == Sampler::kSobol ? "-DSL_SOURCE_SOBOL" : "-DSL_SOURCE_HASH"; }

Image RenderResult::Combined() const {
  Image c = direct;
  for (size_t i = 0; i < c.data.size(); ++i) c.data[i] += indirect.data[i];
  return c;
}

namespace {

// One member's whole render: its session, the G-buffer, the method, and (but for the
// selective method, which merges its two films itself) the merge into the job's film.
RenderResult RenderMember(Scene& scene, const RenderSettings& settings, const MethodDriver& method, FilmLayers layers,
                          const DeviceInfo& device, const Bvh& bvh, Team team) {
  RenderSession session(scene, settings, layers, device, bvh, std::move(team));
  session.RenderGBuffer();
  if (method.light_paths_only || (settings.method == Method::kSelective && settings.omc == OmcMethod::kLt)) {
    // Light paths cannot end on the camera through a delta surface, nor reach it from a
    // light at infinity seen directly: count those pixels.
    const bool env = scene.globals.env_light >= 0;
    for (const GBufferTexel& g : session.film->ReadGBuffer())
      if ((g.flags & SL_GB_DELTA_CAMERA_VERTEX) || (env && (g.flags & SL_GB_MISS))) ++session.stats.unreachable_pixels;
  }
  RenderResult r = method.render(session);
  if (settings.method == Method::kSelective) return r;  // merged by its own Compose()
  if (!session.team.Shared()) {
    MergeStats(session.team, r.stats);  // a job of one: only the job's fields
    return r;
  }
  const long unreachable = r.stats.unreachable_pixels;
  session.stats = r.stats;  // the driver's final statistics, for the merge
  RenderResult job = session.JobResult();
  job.stats.unreachable_pixels = unreachable;
  return job;
}

std::string DeviceLabel(const DeviceInfo& d) {
  std::string s = "device " + std::to_string(d.index) + " (" + d.name + ")";
  if (World().ranks > 1) s = "rank " + std::to_string(World().rank) + " (" + World().host + "): " + s;
  return s;
}

}  // namespace

RenderResult Render(Scene& scene, const RenderSettings& settings) {
  const MethodDriver method = DriverOf(settings.method);
  // A bad SELMLT_KERNELS fails before any work, whether or not this render reaches a
  // kernel that reads it (the selective method may decide not to run MMLT).
  KernelDesignFromEnvironment();
  if (settings.max_depth < 1) throw std::invalid_argument("--max-depth must be at least 1");
  if (settings.spp < 0 || settings.time_seconds < 0) throw std::invalid_argument("--spp and --time must be positive");
  if (!settings.devices.empty() && !settings.device.empty())
    throw std::invalid_argument("--device and --devices cannot both be given");
  FilmLayers layers = method.layers;
  if (settings.method == Method::kSelective && settings.omc == OmcMethod::kLt) layers.camera = false;
  if (settings.method == Method::kSelective && settings.omc == OmcMethod::kPt) layers.splat = false;
  const std::vector<DeviceInfo> devices = ChooseDevices(settings.devices.empty() ? settings.device : settings.devices);

  // The scene on the host, once for every device: depth settings, BVH, triangle order.
  auto t0 = std::chrono::steady_clock::now();
  scene.globals.max_depth = settings.max_depth;
  scene.globals.rr_depth = settings.rr_depth;
  const Bvh bvh = BuildBvh(scene.triangles);
  ApplyBvhOrder(scene, bvh);
  const double bvh_seconds = Seconds(t0);

  if (devices.size() == 1 && !World().active) {
    RenderResult r = RenderMember(scene, settings, method, layers, devices[0], bvh, Team());
    r.stats.setup_seconds += bvh_seconds;
    return r;
  }

  // A job of several members: one thread per device here, and under MPI every rank with
  // its own (src/scale/team.h). A member that fails leaves the job; the others go on.
  auto hub = MakeTeamHub(int(devices.size()));
  std::vector<RenderResult> results(devices.size());
  std::vector<std::string> errors(devices.size());
  std::vector<std::exception_ptr> thrown(devices.size());
  std::vector<char> ok(devices.size(), 0);
  auto run = [&](size_t i) {
    Team team(hub, int(i));
    try {
      results[i] = RenderMember(scene, settings, method, layers, devices[i], bvh, team);
      ok[i] = 1;
    } catch (const std::exception& e) {
      errors[i] = e.what();
      thrown[i] = std::current_exception();
      team.Leave();
    }
  };
  std::vector<std::thread> threads;
  for (size_t i = 1; i < devices.size(); ++i) threads.emplace_back(run, i);
  run(0);
  for (std::thread& t : threads) t.join();
  FinishTeam(hub);

  std::vector<std::string> failures;
  for (size_t i = 0; i < devices.size(); ++i)
    if (!ok[i]) failures.push_back(DeviceLabel(devices[i]) + ": " + errors[i]);
  for (size_t i = 0; i < devices.size(); ++i) {
    if (!ok[i]) continue;
    RenderResult r = std::move(results[i]);
    // The process holding the job's leader writes the outputs.
    for (size_t j = 0; j < devices.size(); ++j) r.stats.job.writes_outputs |= ok[j] && results[j].stats.job.writes_outputs;
    r.stats.job.failures = failures;
    r.stats.setup_seconds += bvh_seconds;
    return r;
  }
  // Every member of this process failed. Alone, that is the render's error; under MPI
  // the other ranks have kept their work and one of them writes the image.
  std::string all;
  for (const std::string& f : failures) all += (all.empty() ? "" : "; ") + f;
  if (!World().active || World().ranks == 1) {
    // The same error everywhere (bad settings, say): as a render on one device reports it.
    bool same = true;
    for (const std::string& e : errors) same = same && e == errors[0];
    if (same) std::rethrow_exception(thrown[0]);
    throw DeviceError("every device failed: " + all);
  }
  RenderResult r;
  r.stats.job.writes_outputs = false;
  r.stats.job.failures = failures;
  return r;
}

}  // namespace selmlt
