// The selmlt command line: render, devices, info, compare.
#include <CLI/CLI.hpp>

#include <selmlt/image.h>
#include <selmlt/render.h>
#include <selmlt/scene.h>

#include "cl/device.h"
#include "cl/program.h"
#include "scale/team.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <sstream>
#include <string>

#include <fcntl.h>
#include <unistd.h>

using namespace selmlt;

namespace {

// A double with the digits a reader needs to recompute from it (metadata).
std::string Fixed9(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", x);
  return b;
}

// Exit codes: 0 fine, 1 device or internal failure, 2 bad input (scene, options, files).
constexpr int kExitDevice = 1;
constexpr int kExitInput = 2;

std::atomic<bool> g_stop{false};

std::atomic<int> g_signal{0};
void OnSignal(int sig) {
  // The first signal stops the render after its current launch and the image so far is
  // written; a second one means the user really wants out (an image being written then
  // leaves no temporary file).
  g_signal = sig;
  if (g_stop.exchange(true)) {
    RemovePartialImageFile();
    std::_Exit(128 + sig);
  }
}

// Fails early, before any work, when `path` cannot be written: a file name, in a
// directory that exists and where a file can be made. Made and removed to know: access()
// says yes to root on a read-only or virtual file system (/proc), which would fail only
// after the render.
void CheckWritable(const std::string& path, const char* option) {
  namespace fs = std::filesystem;
  if (path.empty()) throw ImageError(std::string(option) + ": no file name given");
  fs::path p(path);
  fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::error_code ec;
  if (fs::is_directory(p, ec)) throw ImageError(path + ": cannot write: it is a directory");
  if (!fs::exists(dir, ec)) throw ImageError(path + ": cannot write: directory '" + dir.string() + "' does not exist");
  if (!fs::is_directory(dir, ec)) throw ImageError(path + ": cannot write: '" + dir.string() + "' is not a directory");
  const fs::path probe = dir / ("." + p.filename().string() + ".probe-" + std::to_string(::getpid()));
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
  if (fd < 0)
    throw ImageError(path + ": cannot write: cannot make a file in '" + dir.string() + "' (" + std::strerror(errno) + ")");
  ::close(fd);
  ::unlink(probe.c_str());
}

void PrintWarnings(const Scene& scene) {
  for (auto& w : scene.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
}

Image GBufferImage(const std::vector<GBufferTexel>& g, int w, int h) {
  Image img(w, h, 7);
  for (size_t i = 0; i < g.size(); ++i) {
    float* p = &img.data[i * 7];
    p[0] = float(g[i].object);
    p[1] = float(g[i].material);
    p[2] = g[i].depth;
    p[3] = g[i].normal.x;
    p[4] = g[i].normal.y;
    p[5] = g[i].normal.z;
    p[6] = float(g[i].flags);
  }
  return img;
}

// What `render` writes besides the settings.
struct OutputOptions {
  std::string exr, png, mask_png;
  float exposure = 0;
};

// One-channel image of per-pixel values.
template <class T>
Image PlaneImage(const std::vector<T>& v, int w, int h) {
  Image img(w, h, 1);
  for (size_t i = 0; i < v.size() && i < img.data.size(); ++i) img.data[i] = float(v[i]);
  return img;
}

// The tone-mapped image with the mask over it, for a person to look at: hard pixels
// (alpha = 1) tinted red, region borders drawn dark.
Image MaskOverlay(const Image& srgb, const Mask& mask) {
  Image o = srgb;
  const int w = o.width, h = o.height;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      size_t p = size_t(y) * w + x;
      float* c = &o.data[p * 3];
      const int r = mask.regions[p];
      const bool border = (x + 1 < w && mask.regions[p + 1] != r) || (y + 1 < h && mask.regions[p + w] != r);
      if (border) {
        c[0] = c[1] = c[2] = 0.0f;
      } else if (mask.alpha[p] >= 1.0f) {
        c[0] = 0.5f * c[0] + 0.5f;
        c[1] *= 0.5f;
        c[2] *= 0.5f;
      }
    }
  return o;
}

// MMLT over the whole image (its budget in mutations), and every method that runs MMLT's
// chains (the selective method: where its mask says).
bool WholeImageMmlt(Method m) { return m == Method::kMmlt || m == Method::kMis; }
bool RunsChains(Method m) { return WholeImageMmlt(m) || m == Method::kSelective; }

void WriteOutputs(const RenderResult& r, const Scene& scene, const RenderSettings& st, const OutputOptions& o) {
  const int w = r.direct.width, h = r.direct.height;
  std::vector<ImageLayer> layers;
  layers.push_back({"", r.Combined(), {}});
  layers.push_back({"direct", r.direct, {}});
  layers.push_back({"indirect", r.indirect, {}});
  const bool mask = !r.mask.alpha.empty();
  if (st.method == Method::kSelective) {
    // A checkpoint of the mask's passes holds the OMC film alone: all its indirect light.
    const bool parts = !r.indirect_omc.data.empty();
    layers.push_back({"indirect_omc", parts ? r.indirect_omc : r.indirect, {}});
    layers.push_back({"indirect_mcmc", parts ? r.indirect_mcmc : Image(w, h, 3), {}});
  }
  if (mask) {
    layers.push_back({"noise", PlaneImage(r.mask.noise, w, h), {"Y"}});
    layers.push_back({"region_noise", PlaneImage(r.mask.aggregated, w, h), {"Y"}});
    layers.push_back({"regions", PlaneImage(r.mask.regions, w, h), {"Y"}});
    layers.push_back({"alpha", PlaneImage(r.mask.alpha, w, h), {"Y"}});
  }
  layers.push_back({"gbuffer", GBufferImage(r.gbuffer, w, h), {"object", "material", "depth", "nx", "ny", "nz", "flags"}});
  std::map<std::string, std::string> attrs = {
      {"selmlt:scene", scene.path},
      {"selmlt:method", MethodName(st.method)},
      {"selmlt:spp", std::to_string(r.stats.spp)},
      {"selmlt:seconds", std::to_string(r.stats.render_seconds)},
      {"selmlt:max_depth", std::to_string(st.max_depth)},
      {"selmlt:seed", std::to_string(st.seed)},
      {"selmlt:interrupted", r.stats.interrupted ? "yes" : "no"},
      {"selmlt:device", r.stats.device},
      {"selmlt:launches", std::to_string(r.stats.launches)},
      {"selmlt:longest_launch_seconds", std::to_string(r.stats.longest_launch_seconds)},
  };
  if (r.stats.job.members > 1) {
    attrs["selmlt:devices"] = std::to_string(r.stats.job.devices.size());
    attrs["selmlt:ranks"] = std::to_string(r.stats.job.ranks);
    attrs["selmlt:merge_bytes"] = std::to_string(r.stats.job.merge_bytes);
    attrs["selmlt:merge_seconds"] = std::to_string(r.stats.job.merge_seconds);
    attrs["selmlt:exchanges"] = std::to_string(r.stats.job.exchanges);
    attrs["selmlt:exchange_seconds"] = std::to_string(r.stats.job.exchange_seconds);
    std::string shares;
    for (double w : r.stats.job.work_shares) shares += (shares.empty() ? "" : " ") + std::to_string(w);
    attrs["selmlt:work_shares"] = shares;
  }
  if (!r.stats.job.failures.empty()) {
    std::string f;
    for (const std::string& x : r.stats.job.failures) f += (f.empty() ? "" : "; ") + x;
    attrs["selmlt:failed"] = f;
  }
  if (RunsChains(st.method)) {
    attrs["selmlt:mutations_per_pixel"] = std::to_string(r.stats.mmlt.mutations_per_pixel);
    attrs["selmlt:mmlt_b"] = std::to_string(r.stats.mmlt.b);
  }
  if (!WholeImageMmlt(st.method)) attrs["selmlt:sampler"] = SamplerName(st.sampler);
  if (st.method == Method::kMmlt) attrs["selmlt:mmlt_light"] = MmltLightName(st.mmlt_light);
  if (st.method == Method::kSelective) {
    attrs["selmlt:omc"] = r.stats.selective.omc;
    attrs["selmlt:omc_spp"] = std::to_string(r.stats.selective.omc_spp);
    attrs["selmlt:composite"] = CompositeName(st.composite);
    attrs["selmlt:decision"] = r.stats.selective.decision;
    attrs["selmlt:hard_share"] = std::to_string(r.stats.selective.hard_share);
    if (!r.stats.selective.mmlt_trial.empty()) attrs["selmlt:mmlt_trial"] = r.stats.selective.mmlt_trial;
    if (r.stats.selective.trial_merge_weight > 0)
      attrs["selmlt:omc_trial_weight"] = Fixed9(r.stats.selective.trial_merge_weight);
  }
  size_t bad = WriteExr(o.exr, layers, attrs);
  if (bad) std::fprintf(stderr, "warning: %zu non-finite values written as 0 in %s\n", bad, o.exr.c_str());
  if (!o.png.empty() || !o.mask_png.empty()) {
    Image ldr = ToneMapSrgb(layers[0].image, o.exposure);
    // The binary composite switches method at region borders: smooth the displayed image
    // there, guided by the G-buffer's edges (METHOD.md section 3, the paper's anti-aliasing).
    if (mask && st.composite == Composite::kBinary) AntiAliasMaskEdges(&ldr, r.mask.alpha, r.gbuffer);
    if (!o.png.empty()) WritePngSrgb(o.png, ldr);
    if (!o.mask_png.empty() && mask) WritePngSrgb(o.mask_png, MaskOverlay(ldr, r.mask));
  }
}

// --override NAME=mcmc|omc
MaskOverride ParseOverride(const std::string& arg) {
  size_t eq = arg.rfind('=');
  if (eq == std::string::npos || eq == 0)
    throw std::invalid_argument("--override " + arg + ": expected OBJECT_OR_MATERIAL=mcmc|omc");
  std::string what = arg.substr(eq + 1);
  if (what != "mcmc" && what != "omc")
    throw std::invalid_argument("--override " + arg + ": the value must be 'mcmc' or 'omc', not '" + what + "'");
  return MaskOverride{arg.substr(0, eq), what == "mcmc"};
}

// The per-pixel importance from an image's first channel: the render's size, every value
// in (0, 1].
std::vector<float> ReadImportance(const std::string& path, int width, int height) {
  Image img = ReadImage(path);
  if (img.width != width || img.height != height)
    throw ImageError(path + ": importance is " + std::to_string(img.width) + "x" + std::to_string(img.height) +
                     ", the render " + std::to_string(width) + "x" + std::to_string(height));
  std::vector<float> a(size_t(width) * height);
  for (size_t i = 0; i < a.size(); ++i) {
    float v = img.data[i * img.channels];
    if (!(v > 0.0f && v <= 1.0f))
      throw ImageError(path + ": importance must lie in (0, 1]; pixel (" + std::to_string(i % width) + ", " +
                       std::to_string(i / width) + ") is " + std::to_string(v));
    a[i] = v;
  }
  return a;
}

// Scene options of `render` and `info`: LoadOptions, with the --env map's path (read by
// Loaded, before the scene).
struct SceneOptions : LoadOptions {
  std::string env_path;
};

Scene Loaded(const std::string& path, SceneOptions so) {
  if (!so.env_path.empty()) {
    so.env_map = std::make_shared<const EnvImage>(ReadEnvironmentMap(so.env_path));
    so.env_name = so.env_path;
  }
  return LoadScene(path, so);
}

// --env FILE, --env-strength, --env-rotate and --env-white of `render` and `info`.
void AddEnvironmentOptions(CLI::App* cmd, SceneOptions& lo, bool info) {
  auto* env = cmd->add_option("--env", lo.env_path,
                              info ? "As for render"
                                   : "Light the scene with an equirectangular environment map (EXR or HDR, twice as "
                                     "wide as high, row 0 up (+Y), its middle towards -Z), importance sampled");
  cmd->add_option("--env-strength", lo.env_strength, "Scale of the --env map's radiance")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str()
      ->needs(env);
  cmd->add_option("--env-rotate", lo.env_rotate, "Turn the --env map by DEG about +Y (right-handed: -Z towards -X)")
      ->capture_default_str()
      ->needs(env);
  cmd->add_flag("--env-white", lo.env_white,
                info ? "As for render" : "Light the scene with a uniform white environment (radiance 1)")
      ->excludes(env);
}

int CmdRender(const std::string& scene_path, const OutputOptions& out, RenderSettings st, const SceneOptions& so,
              double checkpoint, const std::string& importance, const std::vector<std::string>& overrides,
              const std::vector<std::string>& selective_only) {
  if (!RunsChains(st.method) && st.mutations_per_pixel > 0)
    throw std::invalid_argument("--mutations-per-pixel applies to --method mmlt, mis and selective only");
  if (st.method != Method::kMmlt && !importance.empty()) throw std::invalid_argument("--importance applies to --method mmlt only");
  if (WholeImageMmlt(st.method) && st.spp > 0)
    throw std::invalid_argument(std::string("--spp does not apply to --method ") + MethodName(st.method) +
                                ": use --mutations-per-pixel or --time");
  if (st.method != Method::kSelective && !selective_only.empty())
    throw std::invalid_argument(selective_only.front() + " applies to --method selective only");
  // The default method under a sample budget below the mask's default: the mask takes
  // them all, or with one sample per pixel (the variance mask needs two halves) the OMC
  // method renders the image alone. A --mask-spp the user gave is checked as given.
  const bool mask_spp_given =
      std::find(selective_only.begin(), selective_only.end(), "--mask-spp") != selective_only.end();
  if (st.method == Method::kSelective && st.time_seconds <= 0 && st.spp > 0 && st.spp < st.mask_spp && !mask_spp_given) {
    if (st.spp >= 2 || st.mask.rule != MaskRule::kVariance) {
      st.mask_spp = st.spp;
    } else {
      // --omc auto: ibpt
      st.method = st.omc == OmcMethod::kPt ? Method::kPt : st.omc == OmcMethod::kLt ? Method::kLt : Method::kIbpt;
    }
  }
  for (const std::string& o : overrides) st.overrides.push_back(ParseOverride(o));
  const std::string& png = out.png;
  const std::string& mask_png = out.mask_png;
  const bool rank0 = World().rank == 0;
  if (!mask_png.empty()) CheckWritable(mask_png, "--mask-png");
  CheckWritable(out.exr, "--output");
  if (!png.empty()) CheckWritable(png, "--png");
  // A device that is not there fails before the scene is read: one line, no scene summary.
  ChooseDevices(st.devices.empty() ? st.device : st.devices);
  Scene scene = Loaded(scene_path, so);
  if (rank0) PrintWarnings(scene);
  if (!importance.empty()) st.importance = ReadImportance(importance, scene.camera.width, scene.camera.height);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  st.stop = &g_stop;
  if (checkpoint > 0) {
    st.checkpoint_seconds = checkpoint;
    st.checkpoint = [&](const RenderResult& r) { WriteOutputs(r, scene, st, out); };
  }
  if (rank0)
    std::fprintf(stderr, "%s: %d triangles, %zu lights, %dx%d, features: %s\n", scene_path.c_str(),
                 int(scene.triangles.size()), scene.lights.size(), scene.camera.width, scene.camera.height,
                 FeatureNames(scene.features).c_str());
  RenderResult r = Render(scene, st);
  // A device that failed: its work is not in the image; the others' is.
  for (const std::string& f : r.stats.job.failures)
    std::fprintf(stderr, "warning: %s; the image holds the other devices' work\n", f.c_str());
  if (!r.stats.job.writes_outputs) return 0;  // another rank writes the job's image
  std::fprintf(stderr, "device: %s\nprogram: %s (%.2f s); setup %.2f s; ", r.stats.device.c_str(),
               r.stats.program_from_cache ? "from cache" : "compiled", r.stats.program_seconds, r.stats.setup_seconds);
  if (WholeImageMmlt(st.method))
    std::fprintf(stderr, "render %.2f s, %.2f mutations/px, %.3f M mutations/s%s\n", r.stats.render_seconds,
                 r.stats.mmlt.mutations_per_pixel, r.stats.mmlt.mutations_per_second / 1e6,
                 r.stats.interrupted ? " (interrupted)" : "");
  else if (st.method == Method::kSelective) {
    // MMLT's figures only where it ran (a trial that dropped it counts: its time was spent).
    char mmlt[160] = "";
    if (r.stats.selective.mcmc_seconds > 0)
      std::snprintf(mmlt, sizeof mmlt, ", mmlt %.2f mutations/px in %.2f s (%.3f M mutations/s; share %.2f%s)",
                    r.stats.mmlt.mutations_per_pixel, r.stats.selective.mcmc_seconds,
                    r.stats.mmlt.mutations_per_second / 1e6, r.stats.selective.mcmc_share, st.mcmc_share_auto ? " auto" : "");
    char merged[96] = "";
    if (r.stats.selective.trial_merge_weight > 0)
      std::snprintf(merged, sizeof merged, " (and ibpt's trial renders, weight %.3f)", r.stats.selective.trial_merge_weight);
    std::fprintf(stderr, "render %.2f s: %s %ld spp in %.2f s%s%s; mask %.3f s on the host%s\n", r.stats.render_seconds,
                 r.stats.selective.omc.c_str(), r.stats.selective.omc_spp, r.stats.selective.omc_seconds, merged, mmlt,
                 r.stats.selective.mask_seconds, r.stats.interrupted ? " (interrupted)" : "");
  } else {
    std::fprintf(stderr, "render %.2f s, %ld spp, %.3f M paths/s%s\n", r.stats.render_seconds, r.stats.spp,
                 r.stats.paths_per_second / 1e6, r.stats.interrupted ? " (interrupted)" : "");
  }
  if (r.stats.job.members > 1) {
    std::string shares;
    for (double w : r.stats.job.work_shares) shares += (shares.empty() ? "" : " ") + std::to_string(int(std::lround(100 * w))) + "%";
    std::fprintf(stderr,
                 "job: %zu devices on %d rank%s, shares of the work %s; %ld exchanges before passes took %.3f s; the "
                 "films merged in %.3f s (%.1f MB sent per device)\n",
                 r.stats.job.devices.size(), r.stats.job.ranks, r.stats.job.ranks == 1 ? "" : "s", shares.c_str(),
                 r.stats.job.exchanges, r.stats.job.exchange_seconds, r.stats.job.merge_seconds,
                 double(r.stats.job.merge_bytes) / 1e6);
  }
  if (RunsChains(st.method) && r.stats.mmlt.chains > 0) {
    const RenderStats::Mmlt& m = r.stats.mmlt;
    std::fprintf(stderr,
                 "mmlt: b = %.6g +- %.2g (bootstrap of %ld paths in %.2f s: %.6g +- %.2g; with the large steps: %ld "
                 "samples); %ld chains; %.2f mutations/px, %.3f M mutations/s; acceptance: large steps %.1f%%, small "
                 "steps %.1f%%; longest run of rejections %ld\n",
                 m.b, m.b_stderr, m.bootstrap_paths, m.bootstrap_seconds, m.bootstrap_b, m.bootstrap_b_stderr,
                 m.b_samples, m.chains, m.mutations_per_pixel,
                 m.mutations_per_second / 1e6, 100.0 * m.large_acceptance, 100.0 * m.small_acceptance,
                 m.max_rejection_run);
  }
  if (r.stats.mmlt.nonfinite_chain_values > 0)
    std::fprintf(stderr, "warning: %zu MMLT chains hold a non-finite or negative state (a bug: please report the scene)\n",
                 r.stats.mmlt.nonfinite_chain_values);
  if (r.stats.nonfinite_film_values > 0)
    std::fprintf(stderr, "warning: %zu non-finite film values read as 0 (a bug: please report the scene)\n",
                 r.stats.nonfinite_film_values);
  if (r.stats.unreachable_pixels > 0) {
    long total = long(scene.camera.width) * scene.camera.height;
    std::fprintf(stderr,
                 st.method == Method::kSelective
                     ? "note: %ld of %ld pixels (%.1f%%) see a delta surface (mirror or smooth glass) or the "
                       "environment first; light tracing cannot reach them, so MMLT renders all their light\n"
                     : "note: %ld of %ld pixels (%.1f%%) see a delta surface (mirror or smooth glass) or the "
                       "environment first; light tracing cannot reach them and leaves them black (flagged in the "
                       "gbuffer layer; --method ibpt renders them)\n",
                 r.stats.unreachable_pixels, total, 100.0 * double(r.stats.unreachable_pixels) / double(total));
  }
  WriteOutputs(r, scene, st, out);
  std::fprintf(stderr, "wrote %s%s%s%s%s\n", out.exr.c_str(), png.empty() ? "" : " and ", png.c_str(),
               mask_png.empty() ? "" : " and ", mask_png.c_str());
  // As a shell reports a process ended by the signal: 130 for SIGINT, 143 for SIGTERM.
  return r.stats.interrupted ? 128 + (g_signal ? int(g_signal) : SIGINT) : 0;
}

int CmdDevices() {
  auto devices = ListDevices();
  if (devices.empty()) {
    std::fprintf(stderr, "error: no OpenCL device found (install an OpenCL driver, e.g. pocl-opencl-icd)\n");
    return kExitDevice;
  }
  // The default is the device a render without --device gets: SELMLT_DEVICE's, if set.
  int def = DefaultDeviceIndex(devices);
  if (const char* env = std::getenv("SELMLT_DEVICE"); env && *env) {
    try {
      def = ChooseDevice("").index;
    } catch (const DeviceError& e) {
      def = -1;
      std::fprintf(stderr, "warning: SELMLT_DEVICE=%s: %s\n", env, e.what());
    }
  }
  for (auto& d : devices)
    std::printf("%s %d: %s\n", d.index == def ? "*" : " ", d.index, d.Describe().c_str());
  std::printf("(* = default; choose with --device INDEX|NAME or SELMLT_DEVICE)\n");
  return 0;
}

int CmdInfo(const std::string& path, const SceneOptions& so) {
  Scene s = Loaded(path, so);
  PrintWarnings(s);
  int emissive = 0, punctual = 0, env = 0;
  for (auto& l : s.lights) {
    if (l.type == SL_LIGHT_TRIANGLE) ++emissive;
    else if (l.type == SL_LIGHT_ENVIRONMENT) ++env;
    else ++punctual;
  }
  std::printf("scene:      %s\n", path.c_str());
  std::printf("triangles:  %zu\nvertices:   %zu\nobjects:    %zu\nmaterials:  %zu\ntextures:   %zu\n",
              s.triangles.size(), s.vertices.size(), s.objects.size(), s.materials.size(), s.textures.size());
  std::printf("bounds:     (%g, %g, %g) - (%g, %g, %g)\n", s.bounds_min[0], s.bounds_min[1], s.bounds_min[2],
              s.bounds_max[0], s.bounds_max[1], s.bounds_max[2]);
  std::printf("lights:     %zu (%d emissive triangles, %d punctual, %d environment)\n", s.lights.size(), emissive,
              punctual, env);
  const Camera& c = s.camera;
  std::printf("camera:     %s at (%g, %g, %g) looking (%g, %g, %g), %dx%d, yfov %.2f deg\n",
              s.default_camera ? "default" : "glTF", c.position.x, c.position.y, c.position.z, c.forward.x,
              c.forward.y, c.forward.z, c.width, c.height, 2 * std::atan(c.tan_half_y) * 180 / M_PI);
  for (size_t i = 0; i < s.materials.size(); ++i) {
    const Material& m = s.materials[i];
    char layers[160] = "";
    if (m.anisotropy.x > 0)
      std::snprintf(layers, sizeof layers, " anisotropy %.3g at %.3g deg", m.anisotropy.x,
                    std::atan2(m.anisotropy.z, m.anisotropy.y) * 180 / M_PI);
    if (m.sheen.x > 0 || m.sheen.y > 0 || m.sheen.z > 0)
      std::snprintf(layers + std::strlen(layers), sizeof layers - std::strlen(layers), " sheen (%.3g %.3g %.3g) roughness %.3g",
                    m.sheen.x, m.sheen.y, m.sheen.z, m.sheen.w);
    if (m.flags & SL_MAT_DISPERSIVE)
      std::snprintf(layers + std::strlen(layers), sizeof layers - std::strlen(layers),
                    " dispersion %.3g (Abbe %.3g)", m.dispersion, 20 / m.dispersion);
    std::printf("material %zu: %s base (%.3g %.3g %.3g) metallic %.3g roughness %.3g ior %.3g transmission %.3g%s%s%s\n",
                i, s.material_names[i].c_str(), m.base_color.x, m.base_color.y, m.base_color.z, m.metallic,
                m.roughness, m.ior, m.transmission, layers,
                (m.emission.x + m.emission.y + m.emission.z) > 0 ? " emissive" : "",
                (m.flags & SL_MAT_DOUBLE_SIDED) ? " double-sided" : "");
  }
  // Light tracing cannot connect a purely specular surface to the camera (mirror or smooth
  // glass). Textures may change this per texel; the material's factors decide here.
  int specular_only = 0;
  for (const Material& m : s.materials) {
    // Anisotropy roughens the tangent direction (surface.h's material_bsdf); sheen is never smooth.
    const float a = m.roughness * m.roughness, strength = m.anisotropy.x;
    const bool sheen = m.sheen.x > 0 || m.sheen.y > 0 || m.sheen.z > 0;
    specular_only += !sheen && sl_all_delta_lobes(sl_anisotropic_alpha(a, strength), m.metallic, m.transmission,
                                                  m.clearcoat, m.clearcoat_roughness * m.clearcoat_roughness);
  }
  if (specular_only)
    std::printf("light tracing: %d purely specular material(s) (mirror or smooth glass); with --method lt, pixels "
                "that see them first stay black\n", specular_only);
  std::printf("features:   %s\n", FeatureNames(s.features).c_str());
  const std::string defines = KernelDefines(s);
  std::printf("kernel variant: %s\n", defines.empty() ? "(base)" : defines.c_str());
  if (!s.unsupported_extensions.empty()) {
    std::printf("ignored extensions:");
    for (auto& e : s.unsupported_extensions) std::printf(" %s", e.c_str());
    std::printf("\n");
  }
  return 0;
}

int CmdCompare(const std::string& a, const std::string& b, int block, const std::string& mask) {
  Image ta = ReadImage(a), tb = ReadImage(b);
  const auto size = [](const Image& i) { return std::to_string(i.width) + "x" + std::to_string(i.height); };
  if (ta.width != tb.width || ta.height != tb.height)
    throw ImageError(a + " is " + size(ta) + " but " + b + " is " + size(tb) + ": compare needs images of one size");
  if (block > std::min(ta.width, ta.height))
    throw std::invalid_argument("--block " + std::to_string(block) + " is larger than the images (" + size(ta) + ")");
  if (block > 1) {
    ta = BlockMean(ta, block);
    tb = BlockMean(tb, block);
  }
  ImageMetrics m = CompareImages(ta, tb);
  std::printf("relMSE %.6g\nMSE %.6g\nLDR_MSE %.6g\nmean_ratio %.6f\n", m.rel_mse, m.mse, m.ldr_mse, m.mean_ratio);
  if (mask.empty()) return 0;
  // The selective render's mask: where MMLT rendered (alpha = 1) and where the OMC method did.
  const Image alpha = ReadImage(mask, "alpha");
  if (alpha.width != ta.width || alpha.height != ta.height)
    throw ImageError(mask + " is " + size(alpha) + " but " + a + " is " + size(ta) + ": --mask needs images of one size");
  std::vector<char> hard(alpha.pixels());
  for (size_t p = 0; p < hard.size(); ++p) hard[p] = alpha.data[p * 3] >= 1.0f;
  std::vector<char> easy(hard.size());
  for (size_t p = 0; p < hard.size(); ++p) easy[p] = !hard[p];
  for (auto [name, sel] : {std::pair{"hard", &hard}, std::pair{"easy", &easy}}) {
    const size_t n = size_t(std::count(sel->begin(), sel->end(), char(1)));
    const ImageMetrics r = CompareImages(ta, tb, sel);
    // share: the part of the whole image's relMSE these pixels make.
    std::printf("%s_pixels %zu\n%s_relMSE %.6g\n%s_relMSE_share %.4f\n%s_LDR_MSE %.6g\n%s_mean_ratio %.6f\n", name, n,
                name, r.rel_mse, name, m.rel_mse > 0 ? r.rel_mse * double(n) / double(hard.size()) / m.rel_mse : 0.0,
                name, r.ldr_mse, name, r.mean_ratio);
  }
  return 0;
}

}  // namespace

int RunCommand(int argc, char** argv) {
  CLI::App app{"selmlt: an OpenCL renderer for hard light: path tracing, light tracing, IBPT, MMLT, and the "
               "selective method that gives MMLT only the pixels where the others leave impulse noise"};
  app.require_subcommand(1);

  // render
  auto* render = app.add_subcommand("render", "Render a glTF scene to an EXR (and optionally a PNG)");
  std::string scene_path;
  OutputOptions out;
  SceneOptions so;
  RenderSettings st;
  // The choices by name: CLI11 checks each against its list (its errors name them), and
  // they are parsed into st once, after the command line.
  // The product default method (README, "Methods"), and its OMC method chosen per render;
  // RenderSettings' own are pt and ibpt.
  std::string method = MethodName(Method::kSelective), omc = OmcMethodName(OmcMethod::kAuto);
  std::string composite = CompositeName(st.composite), mmlt_light = MmltLightName(st.mmlt_light),
              mmlt_normalisation = MmltNormalisationName(st.mmlt_normalisation);
  double checkpoint = 0;
  render->add_option("scene", scene_path, "Scene file (.gltf or .glb)")->required();
  render->add_option("-o,--output", out.exr,
                     "Output EXR (layers: RGB image, direct, indirect, gbuffer; selective also indirect_omc, "
                     "indirect_mcmc, noise, region_noise, regions, alpha)")
      ->required();
  render->add_option("--png", out.png, "Also write a tone-mapped sRGB PNG");
  render->add_option("--method", method,
                     "Rendering method: pt (path tracing), lt (light tracing; pixels that see a mirror, smooth glass "
                     "or the environment first stay black), ibpt (instant bidirectional path tracing), mmlt "
                     "(multiplexed Metropolis light transport), mis (MMLT's chains combined with their large steps "
                     "by MIS, Kelemen et al. 2002), selective (an OMC method, pt or ibpt by a trial unless --omc, "
                     "and MMLT where its noise mask flags hard light and a trial measures that MMLT lowers the error)")
      ->check(CLI::IsMember(MethodNames()))
      ->capture_default_str();
  auto* spp_opt = render->add_option("--spp", st.spp,
                                     "Samples per pixel (default 16 unless --time is given; selective: OMC samples "
                                     "of the image, after the mask's when MMLT runs; the mask takes at most these, "
                                     "and with 1 the OMC method renders alone)")
                      ->check(CLI::PositiveNumber);
  render->add_option("--time", st.time_seconds, "Time budget in seconds for sampling")
      ->check(CLI::PositiveNumber)
      ->excludes(spp_opt);
  render->add_option("--width", so.width, "Image width (default 512, or from --height and the camera's aspect)")
      ->check(CLI::Range(1, 16384));
  render->add_option("--height", so.height, "Image height")->check(CLI::Range(1, 16384));
  render->add_option("--max-depth", st.max_depth, "Maximum scattering events, as pbrt-v4's maxdepth (1 = direct light only)")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  render->add_option("--seed", st.seed, "Random seed")->capture_default_str();
  const std::map<std::string, Sampler> samplers = {{"sobol", Sampler::kSobol}, {"hash", Sampler::kHash}};
  render->add_option("--sampler", st.sampler,
                     "Random numbers of the PT, LT and IBPT paths (and the selective method's OMC part): sobol "
                     "(Owen-scrambled Sobol points, stratified per pixel) or hash (independent numbers); MMLT's "
                     "chains keep their own")
      ->transform(CLI::CheckedTransformer(samplers).description(""))
      ->type_name("TEXT:{sobol,hash}")
      ->default_str("sobol");
  render->add_option("--device", st.device, "OpenCL device: index or name (see 'selmlt devices'); default SELMLT_DEVICE or the first GPU");
  render->add_option("--devices", st.devices,
                     "Render on several devices at once: 'all' or a comma-separated list of indices or names; each "
                     "renders its own share (samples, chains) and the films are merged. Under mpirun, per rank");
  render->add_option("--camera", so.camera, "Index of the glTF camera")->check(CLI::Range(0, 1 << 20))->capture_default_str();
  render->add_option("--exposure", out.exposure, "Exposure in EV for the PNG")->capture_default_str();
  AddEnvironmentOptions(render, so, false);
  render->add_option("--checkpoint", checkpoint, "Write the outputs every SECONDS while rendering")->check(CLI::PositiveNumber);
  render->add_flag("!--no-progress", st.progress, "No progress line");
  render->add_option("--pass-size", st.pass_size,
                     "Samples per pixel (MMLT: mutations per chain) in each pass, instead of passes sized to about "
                     "0.2 s each: with --seed and a sample budget, the same image on every run and machine")
      ->check(CLI::PositiveNumber);
  std::string importance;
  render->add_option("--mutations-per-pixel", st.mutations_per_pixel,
                                     "MMLT: mutations per pixel (default 16 unless --time is given; selective: as "
                                     "many as --spp)")
                      ->check(CLI::PositiveNumber);
  render->add_option("--chains", st.chains,
                     "MMLT: Markov chains run in parallel (default 1024 per compute unit of the device, at least 1024)")
      ->check(CLI::Range(1, 1 << 24));
  render->add_option("--large-step", st.large_step, "MMLT: probability of a large step")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  render->add_option("--small-step", st.small_step,
                     "MMLT: largest small step in primary sample space (steps are log-uniform down to 1/16 of it)")
      ->check(CLI::Range(1e-5, 0.5))
      ->capture_default_str();
  render->add_option("--mmlt-light", mmlt_light,
                     "MMLT: all (every path) or indirect (paths of three segments and more; direct light is "
                     "left to an OMC method)")
      ->check(CLI::IsMember({"all", "indirect"}))
      ->capture_default_str();
  render->add_option("--bootstrap", st.bootstrap,
                     "MMLT: independent paths that estimate the normalisation and seed the chains (default 100 per "
                     "chain, at least 100,000, at most the render's mutations, at least 256 per path length)")
      ->check(CLI::Range(1L, 1L << 30));
  render->add_option("--importance", importance,
                     "MMLT: per-pixel importance image (first channel, values in (0, 1], the render's size); the "
                     "image then estimates importance x radiance");

  // The selective method's options (other methods refuse them when given).
  std::vector<std::string> overrides;
  std::vector<CLI::Option*> selective_opts;
  auto sel = [&](CLI::Option* o) { selective_opts.push_back(o); };
  const char* group = "Selective method";
  sel(render->add_option("--omc", omc,
                         "Selective: the OMC method, ibpt, lt, pt, or auto (a trial of pt and ibpt, two renders of "
                         "half --mask-spp each, picks the one with the lower error per second, or per unit of work "
                         "under --spp, at the end of the budget (each one's convergence measured); pt loses where it is dark and ibpt's light sub-paths carry the light; the "
                         "chosen one's renders are the mask's samples)")
          ->check(CLI::IsMember({"auto", "ibpt", "lt", "pt"}))->capture_default_str()->group(group));
  sel(render->add_option("--mask-spp", st.mask_spp, "Selective: OMC samples per pixel of the render the mask is built from")
          ->check(CLI::Range(1L, 1L << 20))->capture_default_str()->group(group));
  const std::map<std::string, MaskRule> mask_rules = {{"variance", MaskRule::kVariance}, {"paper", MaskRule::kPaper}};
  sel(render->add_option("--mask", st.mask.rule,
                         "Selective: what makes a region hard: variance (the OMC estimate's relative variance per "
                         "sample there, from two independent halves of the mask's samples, at least --hard-variance) "
                         "or paper (impulse noise normalised by the image maximum, --median, --tau, --threshold)")
          ->transform(CLI::CheckedTransformer(mask_rules).description(""))->type_name("TEXT:{variance,paper}")->default_str("variance")->group(group));
  sel(render->add_option("--hard-variance", st.mask.hard_variance,
                         "Selective (--mask variance): a region whose relative variance per sample is at least this is "
                         "hard (OMC would need that many samples per pixel for a relative error of 1 there)")
          ->check(CLI::PositiveNumber)->capture_default_str()->group(group));
  sel(render->add_option("--median", st.mask.median, "Selective (--mask paper): median filter of the noise estimate, 3 (3x3) or 5 (5x5)")
          ->check(CLI::IsMember({3, 5}))->capture_default_str()->group(group));
  sel(render->add_option("--eps", st.mask.eps, "Selective: importance of the pixels OMC renders, in (0, 1)")
          ->check(CLI::Range(1e-6, 0.999999))->capture_default_str()->group(group));
  sel(render->add_option("--threshold", st.mask.threshold,
                         "Selective (--mask paper): T, normalised region noise at or above it makes a region hard (alpha = 1)")
          ->check(CLI::Range(1e-6, 1.0))->capture_default_str()->group(group));
  sel(render->add_option("--tau", st.mask.tau, "Selective (--mask paper): noise values at or below tau take no part in a region's aggregate")
          ->check(CLI::Range(0.0, 1.0))->capture_default_str()->group(group));
  sel(render->add_option("--connectivity", st.mask.connectivity, "Selective: G-buffer regions are 4- or 8-connected")
          ->check(CLI::IsMember({4, 8}))->capture_default_str()->group(group));
  sel(render->add_option("--composite", composite,
                         "Selective: blend (D + I_omc (1 - alpha) + I_mmlt) or binary (each pixel's indirect light "
                         "from one method; the PNG is anti-aliased along the mask's edges)")
          ->check(CLI::IsMember({"blend", "binary"}))->capture_default_str()->group(group));
  sel(render->add_option("--override", overrides,
                         "Selective: NAME=mcmc|omc forces an object (glTF node or mesh name) or material to "
                         "alpha = 1 (mcmc) or eps (omc); repeatable, later ones win")
          ->group(group));
  sel(render->add_flag("--lambertian-omc", st.lambertian_omc,
                       "Selective: every Lambertian (rough, non-metal, opaque) region to eps: the paper's heuristic "
                       "with --omc lt")
          ->group(group));
  std::string mcmc_share = "0.5";
  sel(render->add_option("--mcmc-share", mcmc_share,
                         "Selective: share of the sampling time MMLT's passes get, in [0.01, 0.99], or auto (under "
                         "--time: balanced by the measured variance of the OMC and MMLT parts)")
          ->check([](const std::string& v) -> std::string {
            if (v == "auto") return "";
            try {
              size_t used = 0;
              double x = std::stod(v, &used);
              if (used == v.size() && x >= 0.01 && x <= 0.99) return "";
            } catch (const std::exception&) {
            }
            return "must be a number in [0.01, 0.99] or auto, not '" + v + "'";
          })
          ->capture_default_str()
          ->group(group));
  const std::map<std::string, RenderSettings::MmltGate> gates = {{"measured", RenderSettings::MmltGate::kMeasured},
                                                                 {"mask", RenderSettings::MmltGate::kMask}};
  sel(render->add_option("--mmlt-gate", st.mmlt_gate,
                         "Selective: measured (MMLT's first passes are a trial; it goes on only if its measured error "
                         "per second, or under --spp per unit of work, would lower the image's, else the OMC method "
                         "renders everything) or mask (MMLT renders wherever the mask says)")
          ->transform(CLI::CheckedTransformer(gates).description(""))->type_name("TEXT:{measured,mask}")
          ->default_str("measured")->group(group));
  sel(render->add_option("--mmlt-normalisation", mmlt_normalisation,
                         "Selective: scale of MMLT's image: bootstrap (MMLT's own b, low in most renders where it is "
                         "heavy-tailed) or omc (experimental: per mask class, from the OMC image's totals "
                         "there; right means, but light MMLT has not found in a class is spread over what it has)")
          ->check(CLI::IsMember({"omc", "bootstrap"}))->capture_default_str()->group(group));
  sel(render->add_option("--mask-png", out.mask_png,
                         "Selective: write the tone-mapped image with the mask over it (hard regions red, region "
                         "borders dark)")
          ->group(group));

  auto* devices = app.add_subcommand("devices", "List OpenCL platforms and devices (the default marked *)");

  auto* info = app.add_subcommand("info", "Describe a scene: counts, bounds, materials, lights, camera, features");
  std::string info_path;
  SceneOptions info_scene;
  info->add_option("scene", info_path, "Scene file")->required();
  AddEnvironmentOptions(info, info_scene, true);

  auto* compare = app.add_subcommand("compare", "Error of image A against reference B: relMSE, MSE, LDR MSE, mean ratio");
  std::string ca, cb;
  int block = 1;
  compare->add_option("test", ca, "Test image")->required();
  compare->add_option("reference", cb, "Reference image")->required();
  compare->add_option("--block", block, "Average both over N x N blocks first")->check(CLI::Range(1, 4096));
  std::string compare_mask;
  compare->add_option("--mask", compare_mask,
                      "A selective render's EXR: the errors also over its hard pixels (alpha = 1) and the rest apart")
      ->check(CLI::ExistingFile);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : kExitInput;
  }

  try {
    if (*render) {
      st.method = ParseMethod(method);
      st.omc = ParseOmcMethod(omc);
      st.composite = ParseComposite(composite);
      st.mmlt_light = ParseMmltLight(mmlt_light);
      st.mmlt_normalisation = ParseMmltNormalisation(mmlt_normalisation);
      if (mcmc_share == "auto")
        st.mcmc_share_auto = true;
      else
        st.mcmc_share = std::stod(mcmc_share);
      std::vector<std::string> selective_only;
      for (CLI::Option* o : selective_opts)
        if (o->count() > 0) selective_only.push_back(o->get_name());
      return CmdRender(scene_path, out, st, so, checkpoint, importance, overrides, selective_only);
    }
    if (*devices) return CmdDevices();
    if (*info) return CmdInfo(info_path, info_scene);
    if (*compare) return CmdCompare(ca, cb, block, compare_mask);
  } catch (const SceneError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitInput;
  } catch (const ImageError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitInput;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitInput;
  } catch (const DeviceError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitDevice;
  } catch (const cl::Error& e) {  // a device call with no DeviceError of its own
    std::fprintf(stderr, "error: %s\n", ClFailure("an OpenCL call", e).what());
    return kExitDevice;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitDevice;
  }
  return 0;
}

int main(int argc, char** argv) {
  const MpiWorld& world = InitMpi(&argc, &argv);
  int rc = RunCommand(argc, argv);
  // A rank that stops with an error (bad input, no device) while the others wait in a
  // collective would hang the job: end it.
  if (rc != 0 && world.active && world.ranks > 1 && !g_stop.load()) AbortMpi(rc);
  FinalizeMpi();
  return rc;
}
