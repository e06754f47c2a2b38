// Path tracing converges to analytic answers (furnaces; the environment furnace for every
// method) and to the independent reference of the measured Cornell box. Tolerances come
// from the noise each render measures of itself, not from constants tuned until they pass.
#include <gtest/gtest.h>

#include <selmlt/image.h>
#include <selmlt/render.h>

#include <cmath>
#include <string>

#include "scene_builder.h"
#include "test_support.h"

using namespace selmlt;

namespace {

RenderSettings Quiet(long spp, int max_depth = 64, uint32_t seed = 1) {
  RenderSettings s;
  s.spp = spp;
  s.max_depth = max_depth;
  s.seed = seed;
  s.progress = false;
  return s;
}

struct MeanAndError {
  double mean = 0, standard_error = 0;
  size_t n = 0;
};

// Mean of the luminance of the pixels `use` selects, with the standard error of that
// mean from the spread of the pixels (independent samples of the same expectation).
template <class Pred>
MeanAndError PixelMean(const Image& img, Pred use) {
  double s = 0, s2 = 0;
  size_t n = 0;
  for (size_t p = 0; p < img.pixels(); ++p) {
    if (!use(p)) continue;
    double v = 0.2126 * img.data[p * 3] + 0.7152 * img.data[p * 3 + 1] + 0.0722 * img.data[p * 3 + 2];
    s += v;
    s2 += v * v;
    ++n;
  }
  MeanAndError m;
  m.n = n;
  m.mean = s / double(n);
  double var = std::max(0.0, s2 / double(n) - m.mean * m.mean);
  m.standard_error = std::sqrt(var / double(n));
  return m;
}

}  // namespace

class WhiteFurnace : public ::testing::TestWithParam<float> {};

// Inside a closed Lambertian enclosure of albedo a whose walls emit Le, radiance is
// Le (1 + a + ... + a^D) with D the maximum depth: every pixel, every direction.
TEST_P(WhiteFurnace, ClosedEmittingBoxReachesTheGeometricSeries) {
  const float a = GetParam();
  const float le = 0.5f;
  const int depth = 64;
  Scene scene = test::MakeFurnaceBox(a, le);
  RenderResult r = Render(scene, Quiet(64, depth));
  double expected = 0;
  for (int k = 0; k <= depth; ++k) expected += le * std::pow(double(a), k);
  MeanAndError m = PixelMean(r.Combined(), [](size_t) { return true; });
  // 4.5 standard errors, plus float accumulation (1e-4 relative).
  EXPECT_NEAR(m.mean, expected, 4.5 * m.standard_error + 1e-4 * expected)
      << "albedo " << a << " standard error " << m.standard_error;
  // Direct light of the furnace: the wall seen (Le) plus one bounce (a Le).
  MeanAndError d = PixelMean(r.direct, [](size_t) { return true; });
  EXPECT_NEAR(d.mean, le * (1 + a), 4.5 * d.standard_error + 1e-4);
}

INSTANTIATE_TEST_SUITE_P(Albedos, WhiteFurnace, ::testing::Values(0.0f, 0.5f, 0.8f, 0.95f));

// A convex Lambertian object under a uniform environment of radiance 1 reflects exactly
// its albedo (it cannot see itself); the background is the environment itself.
// Every method: light tracing starts its paths on a disk outside the scene (the
// environment as a light at infinity) and cannot see the background, which it leaves black.
TEST(EnvironmentFurnace, ConvexSphereReflectsItsAlbedo) {
  for (const char* method : {"pt", "lt", "ibpt"})
  for (float a : {0.5f, 1.0f}) {
    Scene scene = test::MakeEnvironmentSphere(a);
    RenderSettings st = Quiet(128);
    st.method = method;
    RenderResult r = Render(scene, st);
    Image img = r.Combined();
    // Pixels on the silhouette mix sphere and background: only pixels whose whole 3x3
    // neighbourhood has the same first hit count.
    const int w = img.width, h = img.height;
    auto uniform_3x3 = [&](size_t p, int object) {
      int x = int(p % w), y = int(p / w);
      if (x == 0 || y == 0 || x == w - 1 || y == h - 1) return false;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          if ((r.gbuffer[(y + dy) * w + x + dx].object >= 0) != (object >= 0)) return false;
      return true;
    };
    auto on_sphere = [&](size_t p) { return uniform_3x3(p, 0); };
    auto background = [&](size_t p) { return uniform_3x3(p, -1); };
    MeanAndError s = PixelMean(img, on_sphere), b = PixelMean(img, background);
    ASSERT_GT(s.n, 100u);
    ASSERT_GT(b.n, 100u);
    EXPECT_NEAR(s.mean, a, 4.5 * s.standard_error + 2e-3 * a) << method << " albedo " << a;
    EXPECT_NEAR(b.mean, std::string(method) == "lt" ? 0.0 : 1.0, 1e-4) << method;
  }
}

// The measured Cornell box against Tungsten's converged BDPT render (../shared/refs).
// The noise of a block mean is estimated from the spread of its 16 pixels (they share
// nearly one expectation; a gradient inside a block only makes the estimate larger, so
// the test stays fair), the reference's from refs/README.md (relMSE 1.7e-6 after 4x4
// blocks at 128). Normalised squared block errors must average about 1 (a bias of a few
// percent makes them grow with the sample count), and block means agree within 2 % RMS.
TEST(CornellReference, PathTracingMatchesTungstenBlockByBlock) {
  const std::string dir = test::SharedDir();
  Image ref = ReadImage(dir + "/refs/cornell-box-tungsten-128.exr");
  LoadOptions lo;
  lo.width = 128;
  lo.height = 128;
  Scene scene = LoadScene(dir + "/scenes/conv-cornell-box-measured/cornell-box.gltf", lo);
  Image t = Render(scene, Quiet(512, 64, 11)).Combined();
  const int B = 4;
  double chi = 0, sum_rel2 = 0;
  size_t n = 0;
  for (int by = 0; by < t.height / B; ++by)
    for (int bx = 0; bx < t.width / B; ++bx)
      for (int c = 0; c < 3; ++c) {
        double st = 0, st2 = 0, sr = 0, rmax = 0;
        for (int y = by * B; y < by * B + B; ++y)
          for (int x = bx * B; x < bx * B + B; ++x) {
            st += t.at(x, y, c);
            st2 += double(t.at(x, y, c)) * t.at(x, y, c);
            sr += ref.at(x, y, c);
            rmax = std::max(rmax, double(ref.at(x, y, c)));
          }
        const double m = st / (B * B), r = sr / (B * B);
        // The black outside of the box (relative error means nothing there) and blocks
        // on the emitter's outline, where a pixel mixes radiance 20 with 0.5 and depends
        // on the sub-pixel placement of the light's edge more than on light transport.
        if (r < 0.02 || (rmax > 2.0 && rmax > 1.1 * r)) continue;
        const double var_pixels = std::max(0.0, st2 / (B * B) - m * m) * (B * B) / (B * B - 1);
        const double var_t = var_pixels / (B * B), var_r = 1.7e-6 * (r * r + 0.01);
        chi += (m - r) * (m - r) / (var_t + var_r + 1e-12);
        sum_rel2 += (m - r) * (m - r) / (r * r);
        ++n;
      }
  ASSERT_GT(n, 2000u);
  EXPECT_LT(chi / double(n), 1.5) << "mean normalised squared error of 4x4 block means";
  EXPECT_LT(std::sqrt(sum_rel2 / double(n)), 0.02) << "RMS relative error of 4x4 block means";
  ImageMetrics im = CompareImages(t, ref);
  EXPECT_NEAR(im.mean_ratio, 1.0, 0.005);
  std::printf("cornell-box 128, 512 spp: mean z^2 %.3f, RMS block error %.4f, mean ratio %.5f\n", chi / double(n),
              std::sqrt(sum_rel2 / double(n)), im.mean_ratio);
}
