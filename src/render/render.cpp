#include <selmlt/render.h>

#include "render/session.h"

#include <stdexcept>

namespace selmlt {

Image RenderResult::Combined() const {
  Image c = direct;
  for (size_t i = 0; i < c.data.size(); ++i) c.data[i] += indirect.data[i];
  return c;
}

RenderResult Render(Scene& scene, const RenderSettings& settings) {
  if (settings.method != "pt") throw std::invalid_argument("unknown method '" + settings.method + "' (available: pt)");
  if (settings.max_depth < 1) throw std::invalid_argument("--max-depth must be at least 1");
  if (settings.spp < 0 || settings.time_seconds < 0) throw std::invalid_argument("--spp and --time must be positive");
  RenderSession session(scene, settings);
  session.RenderGBuffer();
  RenderPathTracing(session);
  return session.Result();
}

}  // namespace selmlt
