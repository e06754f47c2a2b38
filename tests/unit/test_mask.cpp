// The importance mask (METHOD.md section 3): each stage on small images whose answer can
// be worked out by hand, then the whole pipeline and the edge anti-aliasing.
#include "selmlt/mask.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace selmlt {
namespace {

Image Flat(int w, int h, float v, int channels = 3) {
  Image im(w, h, channels);
  for (float& x : im.data) x = v;
  return im;
}

void SetRgb(Image& im, int x, int y, float v) {
  for (int c = 0; c < 3; ++c) im.at(x, y, c) = v;
}

GBufferTexel Texel(int object, int material, float depth = 1.f) {
  GBufferTexel t{};
  t.object = object;
  t.material = material;
  t.depth = depth;
  t.flags = object < 0 ? SL_GB_MISS : 0;
  t.normal = {0.f, 0.f, 1.f, 0.f};
  return t;
}

// A G-buffer where the object (and material, same index) of pixel (x, y) is f(x, y).
std::vector<GBufferTexel> GBuffer(int w, int h, const std::function<int(int, int)>& f) {
  std::vector<GBufferTexel> g;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) g.push_back(Texel(f(x, y), f(x, y)));
  return g;
}

size_t Idx(int w, int x, int y) { return size_t(y) * w + x; }

bool SameBits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Runs f, which must throw std::invalid_argument with `needle` in its message.
void ExpectInvalid(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no exception; expected one mentioning \"" << needle << "\"";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

// ---- ImpulseNoise -------------------------------------------------------------------

TEST(MaskImpulseNoise, FireflyIsOneThereAndZeroElsewhere) {
  for (int median : {3, 5}) {
    // One channel only: the noise is the maximum over channels, so it must still show.
    Image im = Flat(9, 7, 0.2f);
    im.at(4, 3, 1) = 5.f;
    const std::vector<float> n = ImpulseNoise(im, median);
    ASSERT_EQ(n.size(), im.pixels());
    for (int y = 0; y < im.height; ++y)
      for (int x = 0; x < im.width; ++x)
        EXPECT_EQ(n[Idx(9, x, y)], (x == 4 && y == 3) ? 1.f : 0.f) << "median " << median << " at " << x << "," << y;
  }
}

TEST(MaskImpulseNoise, FireflyInTheCornerIsFound) {
  // The corner's 3x3 window is clipped to 4 values (an even count: the lower median).
  for (int median : {3, 5}) {
    Image im = Flat(6, 5, 0.5f);
    SetRgb(im, 0, 0, 3.f);
    const std::vector<float> n = ImpulseNoise(im, median);
    EXPECT_EQ(n[0], 1.f) << median;
    for (size_t i = 1; i < n.size(); ++i) EXPECT_EQ(n[i], 0.f) << median << " pixel " << i;
  }
}

TEST(MaskImpulseNoise, FiveByFiveSeesAThreeByThreeBlobThreeByThreeDoesNot) {
  // A 3x3 blob of 1 on 0: a 3x3 window centred on the blob's centre or edge pixels is
  // mostly blob, so only its 4 corners stand out; every 5x5 window holds at most 9 of 25.
  Image im = Flat(9, 9, 0.f);
  for (int y = 3; y <= 5; ++y)
    for (int x = 3; x <= 5; ++x) SetRgb(im, x, y, 1.f);
  const std::vector<float> n3 = ImpulseNoise(im, 3), n5 = ImpulseNoise(im, 5);
  for (int y = 0; y < 9; ++y)
    for (int x = 0; x < 9; ++x) {
      const bool blob = x >= 3 && x <= 5 && y >= 3 && y <= 5;
      const bool corner = (x == 3 || x == 5) && (y == 3 || y == 5);
      EXPECT_EQ(n3[Idx(9, x, y)], corner ? 1.f : 0.f) << x << "," << y;
      EXPECT_EQ(n5[Idx(9, x, y)], blob ? 1.f : 0.f) << x << "," << y;
    }
}

TEST(MaskImpulseNoise, GradientHasNoNoiseInside) {
  // The median reproduces a linear ramp exactly away from the border. At the right border
  // the clipped window has as many x = W-2 as x = W-1 values and the lower median is
  // W-2's: one ramp step, which alone is the image maximum.
  Image im(8, 6);
  for (int y = 0; y < 6; ++y)
    for (int x = 0; x < 8; ++x) SetRgb(im, x, y, 0.01f * float(x));
  const std::vector<float> n = ImpulseNoise(im, 3);
  for (int y = 0; y < 6; ++y)
    for (int x = 0; x < 8; ++x) EXPECT_NEAR(n[Idx(8, x, y)], x == 7 ? 1.f : 0.f, 1e-5f) << x << "," << y;

  // Next to a real firefly that border step is ~0.
  SetRgb(im, 4, 3, 10.f + 0.04f);
  const std::vector<float> f = ImpulseNoise(im, 3);
  EXPECT_EQ(f[Idx(8, 4, 3)], 1.f);
  for (size_t i = 0; i < f.size(); ++i) {
    if (i == Idx(8, 4, 3)) continue;
    EXPECT_LE(f[i], 1.01e-3f) << "pixel " << i;
  }
}

TEST(MaskImpulseNoise, NormalisedToTheImageMaximum) {
  Image im = Flat(9, 9, 0.f);
  SetRgb(im, 1, 1, 4.f);
  SetRgb(im, 6, 6, 1.f);
  const std::vector<float> n = ImpulseNoise(im, 3);
  EXPECT_EQ(n[Idx(9, 1, 1)], 1.f);
  EXPECT_FLOAT_EQ(n[Idx(9, 6, 6)], 0.25f);
  float max = 0, sum = 0;
  for (float v : n) max = std::max(max, v), sum += v;
  EXPECT_EQ(max, 1.f);
  EXPECT_FLOAT_EQ(sum, 1.25f);

  // No noise at all: zeros, not 0/0.
  for (float v : ImpulseNoise(Flat(5, 4, 0.7f), 5)) EXPECT_EQ(v, 0.f);
}

TEST(MaskImpulseNoise, NonFiniteInputsCountAsZero) {
  Image im = Flat(9, 9, 0.f);
  SetRgb(im, 1, 1, std::numeric_limits<float>::infinity());
  im.at(7, 1, 0) = std::numeric_limits<float>::quiet_NaN();
  SetRgb(im, 5, 6, 2.f);
  const std::vector<float> n = ImpulseNoise(im, 3);
  for (size_t i = 0; i < n.size(); ++i) {
    ASSERT_TRUE(std::isfinite(n[i])) << i;
    EXPECT_EQ(n[i], i == Idx(9, 5, 6) ? 1.f : 0.f) << i;
  }
}

TEST(MaskImpulseNoise, GreyImageAndBadInputs) {
  Image grey = Flat(5, 5, 0.1f, 1);
  grey.at(2, 2, 0) = 1.f;
  const std::vector<float> n = ImpulseNoise(grey, 3);
  EXPECT_EQ(n[Idx(5, 2, 2)], 1.f);
  EXPECT_EQ(n[0], 0.f);
  for (int bad : {0, 1, 2, 4, 7}) ExpectInvalid([&] { ImpulseNoise(Flat(4, 4, 0.f), bad); }, "not 3 or 5");
  ExpectInvalid([] { ImpulseNoise(Flat(4, 4, 0.f, 2), 3); }, "channels");
  Image broken = Flat(4, 4, 0.f);
  broken.data.pop_back();
  ExpectInvalid([&] { ImpulseNoise(broken, 3); }, "entries");
}

// ---- ConnectedRegions ---------------------------------------------------------------

TEST(MaskConnectedRegions, TwoHalvesAreTwoRegions) {
  const auto g = GBuffer(6, 4, [](int x, int) { return x < 3 ? 0 : 1; });
  int count = -1;
  const std::vector<int> r = ConnectedRegions(g, 6, 4, 4, &count);
  EXPECT_EQ(count, 2);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 6; ++x) EXPECT_EQ(r[Idx(6, x, y)], x < 3 ? 0 : 1) << x << "," << y;
}

TEST(MaskConnectedRegions, MaterialSplitsAnObjectAndMissesFormARegion) {
  // Row 0: object 0 material 0 | object 0 material 1 | miss. Row 1 the same.
  std::vector<GBufferTexel> g;
  for (int y = 0; y < 2; ++y) {
    g.push_back(Texel(0, 0));
    g.push_back(Texel(0, 1));
    g.push_back(Texel(-1, -1));
  }
  int count = 0;
  const std::vector<int> r = ConnectedRegions(g, 3, 2, 8, &count);
  EXPECT_EQ(count, 3);
  EXPECT_EQ(r, (std::vector<int>{0, 1, 2, 0, 1, 2}));
}

TEST(MaskConnectedRegions, FourAndEightConnectivityDifferOnADiagonal) {
  // A 3x3 checkerboard: the 5 A pixels touch only at corners, as do the 4 B pixels.
  const auto g = GBuffer(3, 3, [](int x, int y) { return (x + y) % 2; });
  int c4 = 0, c8 = 0;
  const std::vector<int> r4 = ConnectedRegions(g, 3, 3, 4, &c4);
  const std::vector<int> r8 = ConnectedRegions(g, 3, 3, 8, &c8);
  EXPECT_EQ(c4, 9);
  EXPECT_EQ(r4, (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7, 8}));
  EXPECT_EQ(c8, 2);
  EXPECT_EQ(r8, (std::vector<int>{0, 1, 0, 1, 0, 1, 0, 1, 0}));
}

TEST(MaskConnectedRegions, IdsFollowTheScanOrderOfFirstPixels) {
  // Object 5 is split by object 2 into two regions. Object 7 is a U around object 9: one
  // region with one id, though scan order meets its right arm before the bottom joins it.
  //   5 2 5 7 9 7
  //   5 2 5 7 7 7
  const int o[12] = {5, 2, 5, 7, 9, 7, 5, 2, 5, 7, 7, 7};
  const auto g = GBuffer(6, 2, [&](int x, int y) { return o[y * 6 + x]; });
  int count = 0;
  const std::vector<int> r = ConnectedRegions(g, 6, 2, 4, &count);
  EXPECT_EQ(count, 5);
  EXPECT_EQ(r, (std::vector<int>{0, 1, 2, 3, 4, 3, 0, 1, 2, 3, 3, 3}));
  EXPECT_EQ(ConnectedRegions(g, 6, 2, 8), r);  // the count pointer is optional
}

TEST(MaskConnectedRegions, BadInputsThrow) {
  const auto g = GBuffer(3, 3, [](int, int) { return 0; });
  for (int bad : {0, 2, 6}) ExpectInvalid([&] { ConnectedRegions(g, 3, 3, bad); }, "not 4 or 8");
  ExpectInvalid([&] { ConnectedRegions(g, 4, 3, 4); }, "entries");
  int count = -1;
  EXPECT_TRUE(ConnectedRegions({}, 0, 0, 4, &count).empty());
  EXPECT_EQ(count, 0);
}

// ---- AggregateRegions and Threshold -------------------------------------------------

TEST(MaskAggregateRegions, RegionAtOrBelowTauIsZero) {
  // 0.02 equals tau: "above" is strict, so nothing of region 0 counts.
  const std::vector<float> noise = {0.01f, 0.02f, 0.f, 0.5f};
  const std::vector<int> regions = {0, 0, 0, 1};
  const std::vector<float> a = AggregateRegions(noise, regions, 0.02f);
  EXPECT_EQ(a, (std::vector<float>{0.f, 0.f, 0.f, 0.5f}));
}

TEST(MaskAggregateRegions, FireflyRegionIsHalfAverageAndMaximum) {
  // Region 0 (ids interleaved with region 1): values above tau = 0.08 are 0.1, 0.3 and
  // the firefly 1.0; 0.05 is left out. avg = 1.4 / 3, max = 1, so 0.5 (avg + max) = 11/15.
  // Region 1: 0.2 and 0.6 -> avg 0.4, max 0.6 -> 0.5. Region 2 has only 0 -> 0.
  const std::vector<float> noise = {0.1f, 0.2f, 0.3f, 0.05f, 0.6f, 1.f, 0.f};
  const std::vector<int> regions = {0, 1, 0, 0, 1, 0, 2};
  const std::vector<float> a = AggregateRegions(noise, regions, 0.08f);
  ASSERT_EQ(a.size(), noise.size());
  const float r0 = 11.f / 15.f;
  const std::vector<float> want = {r0, 0.5f, r0, r0, 0.5f, r0, 0.f};
  for (size_t i = 0; i < want.size(); ++i) EXPECT_NEAR(a[i], want[i], 1e-6f) << i;
  // Without tau the 0.05 joins region 0's average: (1.45 / 4 + 1) / 2.
  EXPECT_NEAR(AggregateRegions(noise, regions, 0.f)[0], 0.5f * (1.45f / 4.f + 1.f), 1e-6f);
}

TEST(MaskAggregateRegions, BadInputsThrow) {
  ExpectInvalid([] { AggregateRegions({0.f, 1.f}, {0}, 0.f); }, "entries");
  ExpectInvalid([] { AggregateRegions({0.f, 1.f}, {0, -1}, 0.f); }, "negative region id");
}

TEST(MaskThreshold, BelowThresholdIsEpsElseOne) {
  const std::vector<float> t = Threshold({0.f, 0.49f, 0.5f, 0.7f, 1.f}, 0.5f, 0.1f);
  EXPECT_EQ(t, (std::vector<float>{0.1f, 0.1f, 1.f, 1.f, 1.f}));
  EXPECT_EQ(Threshold({0.3f}, 0.25f, 0.05f), std::vector<float>{1.f});
  EXPECT_EQ(Threshold({0.2f}, 0.25f, 0.05f), std::vector<float>{0.05f});
}

// ---- RegionRelativeVariance ----------------------------------------------------------

// Per-sample values of a w x h grey image, `spp` per pixel: `value(pixel, sample)`; returns
// the mask's samples with the first `first` of them as the first part.
MaskSamples Sampled(int w, int h, long spp, long first, const std::function<double(size_t, long)>& value) {
  MaskSamples m{Image(w, h, 1), Image(w, h, 1), spp, first};
  for (size_t p = 0; p < size_t(w) * h; ++p) {
    double a = 0, b = 0;
    for (long k = 0; k < spp; ++k) (k < first ? a : b) += value(p, k);
    m.first.data[p] = float(a / double(first));
    m.indirect.data[p] = float((a + b) / double(spp));
  }
  return m;
}

// A deterministic stand-in for a sample's noise: uniform in [0, 1) from (pixel, sample).
double Unit(size_t p, long k) {
  uint32_t x = uint32_t(p) * 747796405u + uint32_t(k) * 2891336453u + 12345u;
  x ^= x >> 16;
  x *= 0x7feb352du;
  x ^= x >> 15;
  x *= 0x846ca68bu;
  x ^= x >> 16;
  return double(x) / 4294967296.0;
}

TEST(MaskRegionRelativeVariance, OnePixelByHand) {
  // Two samples of 2 then two of 0: m1 = 2, m2 = 0, mean 1; Var = (2 - 0)^2 / (1/2 + 1/2) = 4.
  const MaskSamples m = Sampled(1, 1, 4, 2, [](size_t, long k) { return k < 2 ? 2.0 : 0.0; });
  std::vector<float> per_pixel;
  const std::vector<float> v = RegionRelativeVariance(m, {0}, &per_pixel);
  ASSERT_EQ(v.size(), 1u);
  EXPECT_FLOAT_EQ(v[0], 4.f);
  EXPECT_FLOAT_EQ(per_pixel[0], 4.f);
}

TEST(MaskRegionRelativeVariance, NoiselessIsZeroAndNoLightIsZero) {
  const MaskSamples flat = Sampled(4, 4, 16, 8, [](size_t p, long) { return 0.1 * double(p % 4); });
  for (float v : RegionRelativeVariance(flat, std::vector<int>(16, 0))) EXPECT_EQ(v, 0.f);
  const MaskSamples dark = Sampled(4, 4, 16, 8, [](size_t, long) { return 0.0; });
  for (float v : RegionRelativeVariance(dark, std::vector<int>(16, 0))) EXPECT_EQ(v, 0.f);
}

// Ordinary noise (uniform samples: relative variance per sample 1/3) stays near 1/3 in a
// region of 64 pixels at 16 samples; one sample of 1000 x the mean in one of its pixels
// makes the region's value about 1000^2 / (16 x 64) / (1 + 1000 / 1024)^2, hundreds.
TEST(MaskRegionRelativeVariance, OrdinaryNoiseIsOrderOneAFireflyIsHundreds) {
  auto sample = [](bool firefly) {
    return [=](size_t p, long k) {
      const double u = 2.0 * Unit(p, k);  // mean 1, variance 1/3
      return firefly && p == 5 && k == 3 ? 1000.0 : u;
    };
  };
  const std::vector<int> one_region(64, 0);
  const float ordinary = RegionRelativeVariance(Sampled(8, 8, 16, 8, sample(false)), one_region)[0];
  EXPECT_GT(ordinary, 0.2f);
  EXPECT_LT(ordinary, 0.5f);
  const float firefly = RegionRelativeVariance(Sampled(8, 8, 16, 8, sample(true)), one_region)[0];
  EXPECT_GT(firefly, 100.f);
  EXPECT_LT(firefly, 1000.f);
}

// The paper's rule normalises by the image maximum, so a region's verdict depends on what
// else the image holds; this one does not: region 0's value is the same next to a dim or a
// 1000x brighter (equally noisy) region 1, and each region is judged by its own mean.
TEST(MaskRegionRelativeVariance, ARegionIsJudgedByItsOwnMeanOnly) {
  std::vector<int> halves(64);
  for (size_t p = 0; p < 64; ++p) halves[p] = p % 8 < 4 ? 0 : 1;
  auto image = [&](double right_scale) {
    return Sampled(8, 8, 16, 8, [=](size_t p, long k) { return (p % 8 < 4 ? 1.0 : right_scale) * 2.0 * Unit(p, k); });
  };
  const std::vector<float> dim = RegionRelativeVariance(image(1.0), halves);
  const std::vector<float> bright = RegionRelativeVariance(image(1000.0), halves);
  EXPECT_EQ(dim[0], bright[0]);
  EXPECT_NEAR(bright[7], dim[7], 1e-3 * dim[7]);  // region 1 scaled as a whole: the same relative value
  EXPECT_GT(dim[0], 0.f);
}

TEST(MaskRegionRelativeVariance, NonFinitePixelsTakeNoPartAndBadInputsThrow) {
  MaskSamples m = Sampled(2, 1, 4, 2, [](size_t, long k) { return k < 2 ? 2.0 : 0.0; });
  m.indirect.data[1] = std::numeric_limits<float>::infinity();
  const std::vector<float> v = RegionRelativeVariance(m, {0, 0});
  EXPECT_FLOAT_EQ(v[0], 4.f);
  EXPECT_FLOAT_EQ(v[1], 4.f);
  const MaskSamples ok = Sampled(2, 1, 4, 2, [](size_t, long) { return 1.0; });
  ExpectInvalid([&] { RegionRelativeVariance(MaskSamples{ok.indirect, ok.first, 4, 0}, {0, 0}); }, "first part");
  ExpectInvalid([&] { RegionRelativeVariance(MaskSamples{ok.indirect, ok.first, 4, 4}, {0, 0}); }, "first part");
  ExpectInvalid([&] { RegionRelativeVariance(MaskSamples{ok.indirect, Image(1, 1, 1), 4, 2}, {0, 0}); }, "first part");
  ExpectInvalid([&] { RegionRelativeVariance(ok, {0}); }, "region map");
  ExpectInvalid([&] { RegionRelativeVariance(ok, {0, -1}); }, "negative region id");
}

// The whole variance rule: a strip whose samples hold a firefly is hard, ordinary noise is
// not, pixels that see nothing are never hard; and a noiseless image has no hard pixel.
TEST(MaskBuildMask, VarianceRuleFlagsTheFireflyStripOnly) {
  constexpr int kW = 12, kH = 4;
  const std::vector<GBufferTexel> gbuffer = GBuffer(kW, kH, [](int x, int) { return x < 8 ? x / 4 : -1; });
  const std::vector<std::string> names = {"Wall", "Box"};
  MaskSettings settings;
  settings.hard_variance = 128.f;
  auto build = [&](const std::function<double(size_t, long)>& f) {
    return BuildMask(Sampled(kW, kH, 16, 8, f), gbuffer, settings, {}, names, names, names, 0);
  };
  // Strip 1 (x 4..7) has a firefly of 5000 against samples of mean 1: its value is about
  // (5000 / 8)^2 x 4 / 16 / ((16 + 5000 / 16) / 16)^2 = 232 (at most 16 x 16, when the
  // firefly is all there is). Strip 2 (x 8..11) sees nothing but gets a rare splat.
  const Mask m = build([](size_t p, long k) {
    const int x = int(p % kW);
    if (x >= 8) return p == 9 && k == 0 ? 5.0 : 0.0;
    return (p == 5 && k == 2) ? 5000.0 : 2.0 * Unit(p, k);
  });
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) EXPECT_EQ(m.alpha[Idx(kW, x, y)], x >= 4 && x < 8 ? 1.f : 0.1f) << x << "," << y;
  EXPECT_DOUBLE_EQ(m.hard_share, 1.0 / 3.0);
  EXPECT_EQ(m.aggregated[Idx(kW, 9, 0)], 0.f);
  const Mask quiet = build([](size_t p, long) { return 0.5 + 0.01 * double(p); });
  EXPECT_EQ(quiet.hard_share, 0.0);
  MaskSettings bad;
  bad.hard_variance = 0.f;
  ExpectInvalid([&] { BuildMask(Sampled(kW, kH, 16, 8, Unit), gbuffer, bad, {}, names, names, names, 0); },
                "--hard-variance");
}

// ---- BuildMask ----------------------------------------------------------------------

// Three vertical strips of 4 pixels each, 12x4: object i with material i, a firefly on
// strip 2 (object "Sphere", mesh "SphereMesh", material "glass").
struct Scene {
  static constexpr int kW = 12, kH = 4;
  Image indirect = Flat(kW, kH, 0.3f);
  std::vector<GBufferTexel> gbuffer = GBuffer(kW, kH, [](int x, int) { return x / 4; });
  std::vector<std::string> objects = {"Wall", "Box", "Sphere"};
  std::vector<std::string> meshes = {"WallMesh", "BoxMesh", "SphereMesh"};
  std::vector<std::string> materials = {"white", "red", "glass"};
  Scene() { SetRgb(indirect, 9, 2, 5.f); }

  // The paper's rule: these tests are about its stages and what comes after them.
  Mask Build(const std::vector<MaskOverride>& overrides = {}, int unreachable = 0,
             const std::vector<int>& lambertian = {}, MaskSettings s = Paper()) const {
    return BuildMask(MaskSamples{indirect, {}, 0, 0}, gbuffer, s, overrides, objects, meshes, materials, unreachable,
                     lambertian);
  }
  static MaskSettings Paper() {
    MaskSettings s;
    s.rule = MaskRule::kPaper;
    return s;
  }
};

// The alpha of strip i (all its pixels must agree).
float Strip(const Mask& m, int i) {
  const float a = m.alpha[size_t(i) * 4];
  for (int y = 0; y < Scene::kH; ++y)
    for (int x = 4 * i; x < 4 * i + 4; ++x) EXPECT_EQ(m.alpha[Idx(Scene::kW, x, y)], a) << x << "," << y;
  return a;
}

TEST(MaskBuildMask, FireflyMakesItsWholeRegionHard) {
  const Scene s;
  const Mask m = s.Build();
  ASSERT_EQ(m.alpha.size(), size_t(Scene::kW * Scene::kH));
  EXPECT_EQ(m.region_count, 3);
  EXPECT_EQ(m.regions[Idx(Scene::kW, 0, 0)], 0);
  EXPECT_EQ(m.regions[Idx(Scene::kW, 11, 3)], 2);
  EXPECT_EQ(m.noise[Idx(Scene::kW, 9, 2)], 1.f);
  EXPECT_EQ(m.noise[Idx(Scene::kW, 8, 2)], 0.f);
  // Strip 2: the only value above tau is the firefly's 1, so 0.5 (1 + 1) = 1.
  EXPECT_EQ(m.aggregated[Idx(Scene::kW, 8, 0)], 1.f);
  EXPECT_EQ(m.aggregated[Idx(Scene::kW, 0, 0)], 0.f);
  EXPECT_EQ(Strip(m, 0), 0.1f);
  EXPECT_EQ(Strip(m, 1), 0.1f);
  EXPECT_EQ(Strip(m, 2), 1.f);
  EXPECT_DOUBLE_EQ(m.hard_share, 1.0 / 3.0);

  MaskSettings custom = Scene::Paper();
  custom.eps = 0.25f;
  const Mask c = s.Build({}, 0, {}, custom);
  EXPECT_EQ(Strip(c, 0), 0.25f);
  EXPECT_EQ(Strip(c, 2), 1.f);
}

TEST(MaskBuildMask, OverridesByObjectMeshAndMaterialName) {
  const Scene s;
  const Mask by_object = s.Build({{"Wall", true}});
  EXPECT_EQ(Strip(by_object, 0), 1.f);
  EXPECT_EQ(Strip(by_object, 1), 0.1f);
  EXPECT_EQ(Strip(by_object, 2), 1.f);
  EXPECT_DOUBLE_EQ(by_object.hard_share, 2.0 / 3.0);

  const Mask by_mesh = s.Build({{"SphereMesh", false}});
  EXPECT_EQ(Strip(by_mesh, 0), 0.1f);
  EXPECT_EQ(Strip(by_mesh, 1), 0.1f);
  EXPECT_EQ(Strip(by_mesh, 2), 0.1f);
  EXPECT_DOUBLE_EQ(by_mesh.hard_share, 0.0);

  const Mask by_material = s.Build({{"red", true}});
  EXPECT_EQ(Strip(by_material, 0), 0.1f);
  EXPECT_EQ(Strip(by_material, 1), 1.f);
  EXPECT_EQ(Strip(by_material, 2), 1.f);
}

TEST(MaskBuildMask, MaterialOverrideHitsEveryObjectWithThatMaterial) {
  Scene s;
  // Strip 0's lower half is object 0 with material 1 ("red"): a region of its own.
  for (int y = 2; y < 4; ++y)
    for (int x = 0; x < 4; ++x) s.gbuffer[Idx(Scene::kW, x, y)].material = 1;
  const Mask m = s.Build({{"red", true}});
  EXPECT_EQ(m.region_count, 4);
  for (int y = 0; y < Scene::kH; ++y)
    for (int x = 0; x < 8; ++x)
      EXPECT_EQ(m.alpha[Idx(Scene::kW, x, y)], (x >= 4 || y >= 2) ? 1.f : 0.1f) << x << "," << y;
}

TEST(MaskBuildMask, LaterOverridesWin) {
  const Scene s;
  EXPECT_EQ(Strip(s.Build({{"Box", true}, {"BoxMesh", false}}), 1), 0.1f);
  EXPECT_EQ(Strip(s.Build({{"Box", false}, {"BoxMesh", true}}), 1), 1.f);
}

TEST(MaskBuildMask, UnknownOverrideNameThrows) {
  const Scene s;
  ExpectInvalid([&] { s.Build({{"Nope", true}}); }, "--override Nope: no object, mesh or material of that name");
  // A later bad name fails even after good ones.
  ExpectInvalid([&] { s.Build({{"Wall", true}, {"wall", false}}); }, "--override wall");
  ExpectInvalid([&] { s.Build({{"", true}}); }, "--override");
}

TEST(MaskBuildMask, OmcUnreachablePixelsAreForcedHard) {
  Scene s;
  // Two pixels of strip 0 see a mirror first; a pixel of strip 1 sees nothing.
  s.gbuffer[Idx(Scene::kW, 1, 1)].flags = SL_GB_DELTA_CAMERA_VERTEX;
  s.gbuffer[Idx(Scene::kW, 2, 3)].flags = SL_GB_DELTA_CAMERA_VERTEX;
  s.gbuffer[Idx(Scene::kW, 5, 0)].flags = SL_GB_MISS;
  const Mask m = s.Build({{"Wall", false}}, SL_GB_DELTA_CAMERA_VERTEX);
  for (size_t i = 0; i < m.alpha.size(); ++i) {
    const bool forced = i == Idx(Scene::kW, 1, 1) || i == Idx(Scene::kW, 2, 3);
    const bool strip2 = i % Scene::kW >= 8;
    EXPECT_EQ(m.alpha[i], (forced || strip2) ? 1.f : 0.1f) << i;
  }
  EXPECT_DOUBLE_EQ(m.hard_share, 18.0 / 48.0);
  // Without the flags argument nothing is forced.
  EXPECT_EQ(s.Build({}, 0).alpha[Idx(Scene::kW, 1, 1)], 0.1f);
  EXPECT_EQ(s.Build({}, SL_GB_MISS).alpha[Idx(Scene::kW, 5, 0)], 1.f);
}

TEST(MaskBuildMask, LambertianMaterialsGetEpsUnlessOverridden) {
  const Scene s;
  const Mask m = s.Build({}, 0, {2});
  EXPECT_EQ(Strip(m, 2), 0.1f);
  EXPECT_DOUBLE_EQ(m.hard_share, 0.0);
  // The aggregate still records what the noise said.
  EXPECT_EQ(m.aggregated[Idx(Scene::kW, 8, 0)], 1.f);
  EXPECT_EQ(Strip(s.Build({{"Sphere", true}}, 0, {2}), 2), 1.f);
  EXPECT_EQ(Strip(s.Build({}, 0, {0, 1}), 2), 1.f);
}

TEST(MaskBuildMask, BadSettingsThrowNamingTheOption) {
  const Scene s;
  auto with = [&](const std::function<void(MaskSettings&)>& change, const std::string& option) {
    MaskSettings bad = Scene::Paper();
    change(bad);
    ExpectInvalid([&] { s.Build({}, 0, {}, bad); }, option);
  };
  with([](MaskSettings& b) { b.median = 4; }, "--median");
  with([](MaskSettings& b) { b.eps = 0.f; }, "--eps");
  with([](MaskSettings& b) { b.eps = 1.f; }, "--eps");
  with([](MaskSettings& b) { b.eps = std::nanf(""); }, "--eps");
  with([](MaskSettings& b) { b.threshold = 0.f; }, "--threshold");
  with([](MaskSettings& b) { b.threshold = 1.5f; }, "--threshold");
  with([](MaskSettings& b) { b.tau = -0.01f; }, "--tau");
  with([](MaskSettings& b) { b.connectivity = 6; }, "--connectivity");
  // The limits that are allowed.
  MaskSettings edge = Scene::Paper();
  edge.threshold = 1.f;
  edge.tau = 0.f;
  edge.median = 5;
  edge.connectivity = 8;
  EXPECT_EQ(Strip(s.Build({}, 0, {}, edge), 2), 1.f);
  // A G-buffer of another size.
  ExpectInvalid(
      [&] { BuildMask(MaskSamples{Flat(3, 3, 0.f), {}, 0, 0}, s.gbuffer, Scene::Paper(), {}, s.objects, s.meshes, s.materials, 0); },
      "G-buffer");
}

// ---- AntiAliasMaskEdges -------------------------------------------------------------

// 8x4: left half object 0 colour 0.2 alpha eps, right half object 1 colour 0.8 alpha 1.
struct Edge {
  static constexpr int kW = 8, kH = 4;
  Image ldr = Flat(kW, kH, 0.f);
  std::vector<float> alpha;
  std::vector<GBufferTexel> gbuffer = GBuffer(kW, kH, [](int x, int) { return x < 4 ? 0 : 1; });
  Edge() {
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        SetRgb(ldr, x, y, x < 4 ? 0.2f : 0.8f);
        alpha.push_back(x < 4 ? 0.1f : 1.f);
      }
  }
};

TEST(MaskAntiAliasMaskEdges, SmoothsOnlyPixelsOnMaskChangingOutlines) {
  Edge e;
  const Image before = e.ldr;
  EXPECT_EQ(AntiAliasMaskEdges(&e.ldr, e.alpha, e.gbuffer), 8u);
  for (int y = 0; y < Edge::kH; ++y)
    for (int x = 0; x < Edge::kW; ++x)
      for (int c = 0; c < 3; ++c) {
        // Columns 3 and 4 take a quarter of the other side's colour (its column weighs
        // 4 of 16 inside, 3 of 12 on the top and bottom rows).
        if (x == 3)
          EXPECT_NEAR(e.ldr.at(x, y, c), 0.35f, 1e-6f) << x << "," << y;
        else if (x == 4)
          EXPECT_NEAR(e.ldr.at(x, y, c), 0.65f, 1e-6f) << x << "," << y;
        else
          EXPECT_TRUE(SameBits(e.ldr.at(x, y, c), before.at(x, y, c))) << x << "," << y;
      }
}

TEST(MaskAntiAliasMaskEdges, NeedsBothAMaskChangeAndAGBufferEdge) {
  {  // Mask uniform, outline present: untouched.
    Edge e;
    for (float& a : e.alpha) a = 1.f;
    const Image before = e.ldr;
    EXPECT_EQ(AntiAliasMaskEdges(&e.ldr, e.alpha, e.gbuffer), 0u);
    EXPECT_EQ(e.ldr.data, before.data);
  }
  {  // Mask changes inside one surface (no outline): untouched.
    Edge e;
    for (auto& t : e.gbuffer) t = Texel(0, 0);
    const Image before = e.ldr;
    EXPECT_EQ(AntiAliasMaskEdges(&e.ldr, e.alpha, e.gbuffer), 0u);
    EXPECT_EQ(e.ldr.data, before.data);
  }
  {  // Mask change on an outline, but the colours agree: nothing changes, nothing counted.
    Edge e;
    for (float& v : e.ldr.data) v = 0.5f;
    EXPECT_EQ(AntiAliasMaskEdges(&e.ldr, e.alpha, e.gbuffer), 0u);
    for (float v : e.ldr.data) EXPECT_EQ(v, 0.5f);
  }
}

TEST(MaskAntiAliasMaskEdges, DepthAndNormalEdgesCount) {
  auto run = [](const std::function<void(GBufferTexel&, int x)>& right_half) {
    Edge e;
    for (int y = 0; y < Edge::kH; ++y)
      for (int x = 0; x < Edge::kW; ++x) {
        GBufferTexel& t = e.gbuffer[Idx(Edge::kW, x, y)];
        t = Texel(0, 0);
        if (x >= 4) right_half(t, x);
      }
    return AntiAliasMaskEdges(&e.ldr, e.alpha, e.gbuffer);
  };
  EXPECT_EQ(run([](GBufferTexel& t, int) { t.depth = 2.f; }), 8u);
  EXPECT_EQ(run([](GBufferTexel& t, int) { t.depth = 1.05f; }), 0u);  // 5 %: the same surface
  EXPECT_EQ(run([](GBufferTexel& t, int) { t.normal = {1.f, 0.f, 0.f, 0.f}; }), 8u);
  EXPECT_EQ(run([](GBufferTexel& t, int) { t.normal = {0.f, 0.3f, 1.f, 0.f}; }), 0u);  // cos 0.96
  EXPECT_EQ(run([](GBufferTexel& t, int) { t.material = 3; }), 8u);
}

TEST(MaskAntiAliasMaskEdges, LeavesAFourthChannelAndRejectsMismatches) {
  Edge e;
  Image rgba(Edge::kW, Edge::kH, 4);
  for (int y = 0; y < Edge::kH; ++y)
    for (int x = 0; x < Edge::kW; ++x) {
      for (int c = 0; c < 3; ++c) rgba.at(x, y, c) = e.ldr.at(x, y, c);
      rgba.at(x, y, 3) = x < 4 ? 0.f : 1.f;
    }
  EXPECT_EQ(AntiAliasMaskEdges(&rgba, e.alpha, e.gbuffer), 8u);
  EXPECT_NEAR(rgba.at(3, 1, 0), 0.35f, 1e-6f);
  EXPECT_EQ(rgba.at(3, 1, 3), 0.f);
  EXPECT_EQ(rgba.at(4, 1, 3), 1.f);

  ExpectInvalid([&] { AntiAliasMaskEdges(nullptr, e.alpha, e.gbuffer); }, "no image");
  std::vector<float> short_alpha(e.alpha.begin(), e.alpha.end() - 1);
  ExpectInvalid([&] { AntiAliasMaskEdges(&e.ldr, short_alpha, e.gbuffer); }, "mask");
  ExpectInvalid([&] { AntiAliasMaskEdges(&e.ldr, e.alpha, {}); }, "G-buffer");
}

}  // namespace
}  // namespace selmlt
