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

// The measured Cornell box against Tungsten's converged BDPT render (../shared/refs), at
// 64x64 against its 128x128 image in 2x2 block means (exactly a 64x64 render with a
// one-pixel box filter). Two renders of 256 spp: the noise of every pixel is measured
// from their difference (a 4x4 block here covers four times the area of one at 128x128,
// where the spread of a block's pixels, gradients included, overstated it 2.3x and would
// now 5x), the reference's from refs/README.md (relMSE 2.9e-5 per 128x128 pixel, so
// 2.9e-5 / 64 for a 4x4 block mean here). Normalised squared block errors must average
// about 1 (a bias of a few percent makes them grow with the sample count), and block
// means agree within 2 % RMS beyond their noise (the noise alone makes 1.6 % RMS here, the
// dark corners' blocks most). A block holds as many samples (16 pixels x 512) as one did
// at 128x128.
TEST(CornellReference, PathTracingMatchesTungstenBlockByBlock) {
  const std::string dir = test::SharedDir();
  constexpr int kSize = 64;
  Image ref = BlockMean(ReadImage(dir + "/refs/cornell-box-tungsten-128.exr"), 2);
  ASSERT_EQ(ref.width, kSize);
  Image two[2];
  for (int i = 0; i < 2; ++i) {
    LoadOptions lo;
    lo.width = kSize;
    lo.height = kSize;
    Scene scene = LoadScene(dir + "/scenes/conv-cornell-box-measured/cornell-box.gltf", lo);
    two[i] = Render(scene, Quiet(256, 64, 11 + 7919u * uint32_t(i))).Combined();
  }
  Image t = two[0];
  for (size_t i = 0; i < t.data.size(); ++i) t.data[i] = 0.5f * (two[0].data[i] + two[1].data[i]);
  const int B = 4;
  double chi = 0, sum_rel2 = 0, noise_rel2 = 0;
  size_t n = 0;
  for (int by = 0; by < t.height / B; ++by)
    for (int bx = 0; bx < t.width / B; ++bx)
      for (int c = 0; c < 3; ++c) {
        double st = 0, var_t = 0, sr = 0, rmax = 0;
        for (int y = by * B; y < by * B + B; ++y)
          for (int x = bx * B; x < bx * B + B; ++x) {
            st += t.at(x, y, c);
            const double d = double(two[0].at(x, y, c)) - two[1].at(x, y, c);
            var_t += d * d / 4;  // of the two renders' mean at this pixel
            sr += ref.at(x, y, c);
            rmax = std::max(rmax, double(ref.at(x, y, c)));
          }
        const double m = st / (B * B), r = sr / (B * B);
        // The black outside of the box (relative error means nothing there) and blocks
        // on the emitter's outline, where a pixel mixes radiance 20 with 0.5 and depends
        // on the sub-pixel placement of the light's edge more than on light transport.
        if (r < 0.02 || (rmax > 2.0 && rmax > 1.1 * r)) continue;
        var_t /= B * B * B * B;
        const double var_r = 2.9e-5 / (B * B * 4) * (r * r + 0.01);
        chi += (m - r) * (m - r) / (var_t + var_r + 1e-12);
        sum_rel2 += (m - r) * (m - r) / (r * r);
        noise_rel2 += (var_t + var_r) / (r * r);
        ++n;
      }
  // The mean of z^2 for t with 16 degrees of freedom (a block's variance from 16 pixel
  // differences) is 1.14, its standard error over 600 values 0.075: 1.5 is 4.8 of them above.
  ASSERT_GT(n, 600u);
  EXPECT_LT(chi / double(n), 1.5) << "mean normalised squared error of 4x4 block means";
  // Measured 1.80 % RMS of which 1.58 % noise, so 0.86 % beyond it (its own noise about 0.5 %).
  const double excess = std::sqrt(std::max(0.0, sum_rel2 - noise_rel2) / double(n));
  EXPECT_LT(excess, 0.02) << "RMS relative error of 4x4 block means beyond their noise";
  ImageMetrics im = CompareImages(t, ref);
  EXPECT_NEAR(im.mean_ratio, 1.0, 0.005);
  std::printf("cornell-box 64, 2 x 256 spp: %zu block values, mean z^2 %.3f, RMS block error %.4f (noise %.4f, beyond "
              "it %.4f), mean ratio %.5f\n",
              n, chi / double(n), std::sqrt(sum_rel2 / double(n)), std::sqrt(noise_rel2 / double(n)), excess,
              im.mean_ratio);
}
