#include "checked_render.h"

#include <gtest/gtest.h>

#include <cmath>

namespace selmlt::test {

RenderResult CheckedRender(const std::string& path, int size, const RenderSettings& settings, const SceneEdit& edit) {
  LoadOptions lo;
  lo.width = size;
  lo.height = size;
  Scene scene = LoadScene(path, lo);
  if (edit) edit(scene);
  RenderResult r = Render(scene, settings);
  // The kernels drop every invalid contribution whole: nothing non-finite reaches the
  // film's sums or a chain's state.
  EXPECT_EQ(r.stats.nonfinite_film_values, 0u) << settings.method << " " << path;
  EXPECT_EQ(r.stats.mmlt.nonfinite_chain_values, 0u) << settings.method << " " << path;
  size_t invalid = 0;
  for (const Image* img : {&r.direct, &r.indirect})
    for (float v : img->data) invalid += !(std::isfinite(v) && v >= 0.0f);
  EXPECT_EQ(invalid, 0u) << settings.method << " " << path;
  return r;
}

}  // namespace selmlt::test
