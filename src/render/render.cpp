#include <selmlt/render.h>

#include "render/session.h"

#include <stdexcept>

namespace selmlt {

namespace {

struct Method {
  const char* name;
  FilmLayers layers;  // only what the method writes is allocated
  RenderResult (*render)(RenderSession&);
  bool light_paths_only;  // cannot reach pixels that see a delta surface first
};

const Method kMethods[] = {
    {"pt", {true, false}, RenderPathTracing, false},
    {"lt", {false, true}, RenderLightTracing, true},
    {"ibpt", {true, true}, RenderIbpt, false},
    {"mmlt", {false, true}, RenderMmlt, false},
    {"mis", {false, true}, RenderMmlt, false},
    {"selective", {true, true}, RenderSelective, false},  // the OMC film of --omc ibpt (lt: below)
};

}  // namespace

std::vector<std::string> MethodNames() {
  std::vector<std::string> names;
  for (const Method& m : kMethods) names.push_back(m.name);
  return names;
}

Image RenderResult::Combined() const {
  Image c = direct;
  for (size_t i = 0; i < c.data.size(); ++i) c.data[i] += indirect.data[i];
  return c;
}

RenderResult Render(Scene& scene, const RenderSettings& settings) {
  const Method* method = nullptr;
  for (const Method& m : kMethods)
    if (settings.method == m.name) method = &m;
  if (!method) {
    std::string list;
    for (const std::string& n : MethodNames()) list += (list.empty() ? "" : ", ") + n;
    throw std::invalid_argument("unknown method '" + settings.method + "' (available: " + list + ")");
  }
  if (settings.max_depth < 1) throw std::invalid_argument("--max-depth must be at least 1");
  if (settings.spp < 0 || settings.time_seconds < 0) throw std::invalid_argument("--spp and --time must be positive");
  FilmLayers layers = method->layers;
  if (settings.method == "selective" && settings.omc == "lt") layers.camera = false;
  RenderSession session(scene, settings, layers);
  session.RenderGBuffer();
  if (method->light_paths_only || (settings.method == "selective" && settings.omc == "lt")) {
    // Light paths cannot end on the camera through a delta surface, nor reach it from a
    // light at infinity seen directly: count those pixels.
    const bool env = scene.globals.env_light >= 0;
    for (const GBufferTexel& g : session.film->ReadGBuffer())
      if ((g.flags & SL_GB_DELTA_CAMERA_VERTEX) || (env && (g.flags & SL_GB_MISS))) ++session.stats.unreachable_pixels;
  }
  return method->render(session);
}

}  // namespace selmlt
