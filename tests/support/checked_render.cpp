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
  for (const Image* img : {&r.direct, &r.indirect, &r.indirect_omc, &r.indirect_mcmc})
    for (float v : img->data) invalid += !(std::isfinite(v) && v >= 0.0f);
  EXPECT_EQ(invalid, 0u) << settings.method << " " << path;
  // The selective method's importance: in (0, 1] everywhere, and its noise in [0, 1].
  size_t bad_mask = 0;
  for (float a : r.mask.alpha) bad_mask += !(a > 0.0f && a <= 1.0f);
  for (float n : r.mask.noise) bad_mask += !(n >= 0.0f && n <= 1.0f);
  EXPECT_EQ(bad_mask, 0u) << settings.method << " " << path;
  return r;
}

}  // namespace selmlt::test
