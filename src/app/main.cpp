// The selmlt command line: render, devices, info, compare.
#include <CLI/CLI.hpp>

#include <selmlt/image.h>
#include <selmlt/render.h>
#include <selmlt/scene.h>

#include "cl/device.h"
#include "cl/program.h"

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <sstream>
#include <string>

#include <unistd.h>

using namespace selmlt;

namespace {

// Exit codes: 0 fine, 1 device or internal failure, 2 bad input (scene, options, files).
constexpr int kExitDevice = 1;
constexpr int kExitInput = 2;

std::atomic<bool> g_stop{false};

void OnSignal(int) {
  // Second signal: the user really wants out.
  if (g_stop.exchange(true)) std::_Exit(130);
}

// Fails early, before any work, when `path` cannot be written: its directory must exist
// and be writable.
void CheckWritable(const std::string& path) {
  namespace fs = std::filesystem;
  fs::path p(path);
  fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw ImageError(path + ": cannot write: directory '" + dir.string() + "' does not exist");
  if (::access(dir.c_str(), W_OK) != 0) throw ImageError(path + ": cannot write: directory '" + dir.string() + "' is not writable");
  if (fs::is_directory(p, ec)) throw ImageError(path + ": cannot write: it is a directory");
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

void WriteOutputs(const RenderResult& r, const Scene& scene, const RenderSettings& st, const std::string& exr,
                  const std::string& png, float exposure) {
  std::vector<ImageLayer> layers;
  layers.push_back({"", r.Combined(), {}});
  layers.push_back({"direct", r.direct, {}});
  layers.push_back({"indirect", r.indirect, {}});
  layers.push_back({"gbuffer", GBufferImage(r.gbuffer, r.direct.width, r.direct.height),
                    {"object", "material", "depth", "nx", "ny", "nz", "flags"}});
  std::map<std::string, std::string> attrs = {
      {"selmlt:scene", scene.path},
      {"selmlt:method", st.method},
      {"selmlt:spp", std::to_string(r.stats.spp)},
      {"selmlt:seconds", std::to_string(r.stats.render_seconds)},
      {"selmlt:max_depth", std::to_string(st.max_depth)},
      {"selmlt:seed", std::to_string(st.seed)},
      {"selmlt:interrupted", r.stats.interrupted ? "yes" : "no"},
      {"selmlt:device", r.stats.device},
  };
  size_t bad = WriteExr(exr, layers, attrs);
  if (bad) std::fprintf(stderr, "warning: %zu non-finite values written as 0 in %s\n", bad, exr.c_str());
  if (!png.empty()) WritePng(png, layers[0].image, exposure);
}

int CmdRender(const std::string& scene_path, const std::string& out, const std::string& png, RenderSettings st,
              int width, int height, int camera, float exposure, bool env_white, double checkpoint) {
  CheckWritable(out);
  if (!png.empty()) CheckWritable(png);
  LoadOptions lo;
  lo.env_white = env_white;
  lo.camera = camera;
  lo.width = width;
  lo.height = height;
  Scene scene = LoadScene(scene_path, lo);
  PrintWarnings(scene);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  st.stop = &g_stop;
  if (checkpoint > 0) {
    st.checkpoint_seconds = checkpoint;
    st.checkpoint = [&](const RenderResult& r) { WriteOutputs(r, scene, st, out, png, exposure); };
  }
  std::fprintf(stderr, "%s: %d triangles, %zu lights, %dx%d, features: %s\n", scene_path.c_str(),
               int(scene.triangles.size()), scene.lights.size(), scene.camera.width, scene.camera.height,
               FeatureNames(scene.features).c_str());
  RenderResult r = Render(scene, st);
  std::fprintf(stderr, "device: %s\nprogram: %s (%.2f s); setup %.2f s; render %.2f s, %ld spp, %.3f M paths/s%s\n",
               r.stats.device.c_str(), r.stats.program_from_cache ? "from cache" : "compiled", r.stats.program_seconds,
               r.stats.setup_seconds, r.stats.render_seconds, r.stats.spp, r.stats.paths_per_second / 1e6,
               r.stats.interrupted ? " (interrupted)" : "");
  if (r.stats.nonfinite_film_values > 0)
    std::fprintf(stderr, "warning: %zu non-finite film values read as 0 (a bug: please report the scene)\n",
                 r.stats.nonfinite_film_values);
  if (r.stats.unreachable_pixels > 0) {
    long total = long(scene.camera.width) * scene.camera.height;
    std::fprintf(stderr,
                 "note: %ld of %ld pixels (%.1f%%) see a delta surface (mirror or smooth glass) or the environment "
                 "first; light tracing cannot reach them and leaves them black (flagged in the gbuffer layer; "
                 "--method ibpt renders them)\n",
                 r.stats.unreachable_pixels, total, 100.0 * double(r.stats.unreachable_pixels) / double(total));
  }
  WriteOutputs(r, scene, st, out, png, exposure);
  std::fprintf(stderr, "wrote %s%s%s\n", out.c_str(), png.empty() ? "" : " and ", png.c_str());
  return r.stats.interrupted ? 130 : 0;
}

int CmdDevices() {
  auto devices = ListDevices();
  if (devices.empty()) {
    std::fprintf(stderr, "error: no OpenCL device found (install an OpenCL driver, e.g. pocl-opencl-icd)\n");
    return kExitDevice;
  }
  int def = DefaultDeviceIndex(devices);
  for (auto& d : devices)
    std::printf("%s %d: %s\n", d.index == def ? "*" : " ", d.index, d.Describe().c_str());
  std::printf("(* = default; choose with --device INDEX|NAME or SELMLT_DEVICE)\n");
  return 0;
}

int CmdInfo(const std::string& path, bool env_white) {
  LoadOptions lo;
  lo.env_white = env_white;
  Scene s = LoadScene(path, lo);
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
    std::printf("material %zu: %s base (%.3g %.3g %.3g) metallic %.3g roughness %.3g ior %.3g transmission %.3g%s%s\n",
                i, s.material_names[i].c_str(), m.base_color.x, m.base_color.y, m.base_color.z, m.metallic,
                m.roughness, m.ior, m.transmission,
                (m.emission.x + m.emission.y + m.emission.z) > 0 ? " emissive" : "",
                (m.flags & SL_MAT_DOUBLE_SIDED) ? " double-sided" : "");
  }
  // Light tracing cannot connect a purely specular surface to the camera (mirror or smooth
  // glass). Textures may change this per texel; the material's factors decide here.
  int specular_only = 0;
  for (const Material& m : s.materials)
    specular_only += sl_all_delta_lobes(m.roughness * m.roughness, m.metallic, m.transmission, m.clearcoat,
                                        m.clearcoat_roughness * m.clearcoat_roughness);
  if (specular_only)
    std::printf("light tracing: %d purely specular material(s) (mirror or smooth glass); with --method lt, pixels "
                "that see them first stay black\n", specular_only);
  std::printf("features:   %s\n", FeatureNames(s.features).c_str());
  std::printf("kernel variant: %s\n", FeatureDefines(s.features).empty() ? "(base)" : FeatureDefines(s.features).c_str());
  if (!s.unsupported_extensions.empty()) {
    std::printf("ignored extensions:");
    for (auto& e : s.unsupported_extensions) std::printf(" %s", e.c_str());
    std::printf("\n");
  }
  return 0;
}

int CmdCompare(const std::string& a, const std::string& b, int block) {
  Image ta = ReadImage(a), tb = ReadImage(b);
  if (block > 1) {
    ta = BlockMean(ta, block);
    tb = BlockMean(tb, block);
  }
  ImageMetrics m = CompareImages(ta, tb);
  std::printf("relMSE %.6g\nMSE %.6g\nLDR_MSE %.6g\nmean_ratio %.6f\n", m.rel_mse, m.mse, m.ldr_mse, m.mean_ratio);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"selmlt: an OpenCL renderer for hard light (path tracing, light tracing and IBPT now; MMLT and "
               "the selective method as they land)"};
  app.require_subcommand(1);

  // render
  auto* render = app.add_subcommand("render", "Render a glTF scene to an EXR (and optionally a PNG)");
  std::string scene_path, out, png;
  RenderSettings st;
  int width = 0, height = 0, camera = 0;
  float exposure = 0;
  bool env_white = false;
  double checkpoint = 0;
  render->add_option("scene", scene_path, "Scene file (.gltf or .glb)")->required();
  render->add_option("-o,--output", out, "Output EXR (layers: RGB image, direct, indirect, gbuffer)")->required();
  render->add_option("--png", png, "Also write a tone-mapped sRGB PNG");
  render->add_option("--method", st.method,
                     "Rendering method: pt (path tracing), lt (light tracing; pixels that see a mirror, smooth glass "
                     "or the environment first stay black), ibpt (instant bidirectional path tracing)")
      ->check(CLI::IsMember(MethodNames()))
      ->capture_default_str();
  auto* spp_opt = render->add_option("--spp", st.spp, "Samples per pixel (default 16 unless --time is given)")
                      ->check(CLI::PositiveNumber);
  render->add_option("--time", st.time_seconds, "Time budget in seconds for sampling")
      ->check(CLI::PositiveNumber)
      ->excludes(spp_opt);
  render->add_option("--width", width, "Image width (default 512, or from --height and the camera's aspect)")
      ->check(CLI::Range(1, 16384));
  render->add_option("--height", height, "Image height")->check(CLI::Range(1, 16384));
  render->add_option("--max-depth", st.max_depth, "Maximum scattering events, as pbrt-v4's maxdepth (1 = direct light only)")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  render->add_option("--seed", st.seed, "Random seed")->capture_default_str();
  render->add_option("--device", st.device, "OpenCL device: index or name (see 'selmlt devices'); default SELMLT_DEVICE or the first GPU");
  render->add_option("--camera", camera, "Index of the glTF camera")->check(CLI::NonNegativeNumber)->capture_default_str();
  render->add_option("--exposure", exposure, "Exposure in EV for the PNG")->capture_default_str();
  render->add_flag("--env-white", env_white, "Light the scene with a uniform white environment (radiance 1)");
  render->add_option("--checkpoint", checkpoint, "Write the outputs every SECONDS while rendering")->check(CLI::PositiveNumber);
  render->add_flag("!--no-progress", st.progress, "No progress line");

  auto* devices = app.add_subcommand("devices", "List OpenCL platforms and devices (the default marked *)");

  auto* info = app.add_subcommand("info", "Describe a scene: counts, bounds, materials, lights, camera, features");
  std::string info_path;
  bool info_env = false;
  info->add_option("scene", info_path, "Scene file")->required();
  info->add_flag("--env-white", info_env, "As for render");

  auto* compare = app.add_subcommand("compare", "Error of image A against reference B: relMSE, MSE, LDR MSE, mean ratio");
  std::string ca, cb;
  int block = 1;
  compare->add_option("test", ca, "Test image")->required();
  compare->add_option("reference", cb, "Reference image")->required();
  compare->add_option("--block", block, "Average both over N x N blocks first")->check(CLI::Range(1, 4096));

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : kExitInput;
  }

  try {
    if (*render) return CmdRender(scene_path, out, png, st, width, height, camera, exposure, env_white, checkpoint);
    if (*devices) return CmdDevices();
    if (*info) return CmdInfo(info_path, info_env);
    if (*compare) return CmdCompare(ca, cb, block);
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
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitDevice;
  }
  return 0;
}
