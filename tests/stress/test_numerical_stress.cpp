// Numerical stress (issue 6): the stress scenes `scenes/make_scenes.py --stress DIR`
// writes, each rendered by every method at 32x32 with tiny budgets through
// test::CheckedRender (no non-finite film sum or chain state, every pixel finite and
// >= 0), with what each scene allows to be asserted on top:
//
// - every scene is a closed room whose emitted radiance is at most L and whose diffuse
//   albedo is at most a = 0.5 (every other BSDF conserves energy), so no radiance exceeds
//   L / (1 - a) = 2 L (the furnace bound; its sup argument: radiance leaving a wall is
//   Le + a x an average of incoming radiance, and lossless surfaces only average);
// - stress-furnace: every surface emits 1 and reflects 0.5, the radiance is exactly
//   sum_{k <= max_depth} 0.5^k everywhere, through walls of sliver triangles (aspect
//   1e-6);
// - stress-inside-box: the camera inside a closed opaque box: exactly 0;
// - the scale variants of stress-box (1e-4, 1e4, offset 1e5) render the same image as
//   scale 1 (radiance is scale-invariant), and the emitter variants 1e-6 and 1e6 the
//   image times 1e-7 and 1e5 (L = 10 at scale 1), and the lamp of 1e-8 the ceiling's
//   area with the same power nearly the same image;
// - stress-hidden-lamp (a lamp in a closed shade with one gap): every method finds light;
// - stress-materials (roughness 0, 1e-4, 1 of glossy and metal, ior 1 and 3, total
//   internal reflection, coincident patches), stress-grazing (camera 1 mm above a floor,
//   a lamp at its level) and stress-lamp-in-glass: the checks and the furnace bound.
//
// The same seed gives every variant the same random numbers, so two variants differ only
// by floating-point rounding and the ray epsilon, not by Monte Carlo noise: the bounds
// below are far tighter than the noise (whose size each test prints for comparison).
#include <gtest/gtest.h>

#include <selmlt/image.h>
#include <selmlt/render.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "checked_render.h"
#include "test_support.h"

using namespace selmlt;

namespace {

constexpr int kSize = 32;
constexpr int kMaxDepth = 8;
constexpr double kAlbedo = 0.5;  // the stress scenes' largest diffuse albedo (STRESS_ALBEDO)

const std::vector<std::string> kMethods = {"pt", "lt", "ibpt", "mmlt", "mis", "selective"};

// The stress scenes, written once per test process.
const std::string& StressDir() {
  static const std::string dir = [] {
    std::string d = test::TempDir() + "/stress-scenes";
    std::string cmd = "python3 '" + test::SourceDir() + "/scenes/make_scenes.py' --stress '" + d + "' > /dev/null";
    int rc = std::system(cmd.c_str());
    if (rc != 0) ADD_FAILURE() << "scene generator failed (" << rc << "): " << cmd;
    return d;
  }();
  return dir;
}
std::string ScenePath(const std::string& name) { return StressDir() + "/" + name + "/" + name + ".gltf"; }

RenderSettings Settings(const std::string& method, uint32_t seed) {
  RenderSettings st;
  st.method = method;
  st.max_depth = kMaxDepth;
  st.seed = seed;
  st.progress = false;
  if (method == "mmlt" || method == "mis") {
    st.mutations_per_pixel = 8;
    st.chains = 1024;
    st.bootstrap = 20000;
  } else if (method == "selective") {
    st.spp = 8;
    st.mask_spp = 4;
    st.mutations_per_pixel = 8;
    st.chains = 1024;
    st.bootstrap = 20000;
  } else {
    st.spp = 8;
  }
  return st;
}

RenderResult RenderScene(const std::string& name, const std::string& method, uint32_t seed = 1) {
  return test::CheckedRender(ScenePath(name), kSize, Settings(method, seed));
}

double Lum(const Image& img, int x, int y) {
  return 0.2126 * img.at(x, y, 0) + 0.7152 * img.at(x, y, 1) + 0.0722 * img.at(x, y, 2);
}
double MeanLum(const Image& img) {
  double m = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) m += Lum(img, x, y);
  return m / (img.width * img.height);
}
double MaxValue(const Image& img) {
  double m = 0;
  for (float v : img.data) m = std::max(m, double(v));
  return m;
}
// Fraction of pixels (any channel) above `v`.
double ShareAbove(const Image& img, double v) {
  long n = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      n += std::max({img.at(x, y, 0), img.at(x, y, 1), img.at(x, y, 2)}) > v;
  return double(n) / (img.width * img.height);
}
// The standard error of the image's mean luminance as the pixels' own spread says
// (pixels as independent: an upper bound here, as it counts the image's structure too).
double MeanStderr(const Image& img) {
  double m = MeanLum(img), v = 0;
  const int n = img.width * img.height;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) v += (Lum(img, x, y) - m) * (Lum(img, x, y) - m);
  return std::sqrt(v / (n - 1) / n);
}

// Renders are shared between the tests: one per (scene, method, seed).
const RenderResult& Rendered(const std::string& name, const std::string& method, uint32_t seed = 1) {
  static std::map<std::string, RenderResult> cache;
  const std::string key = name + "/" + method + "/" + std::to_string(seed);
  auto it = cache.find(key);
  if (it == cache.end()) it = cache.emplace(key, RenderScene(name, method, seed)).first;
  return it->second;
}
const Image& Combined(const std::string& name, const std::string& method, uint32_t seed = 1) {
  static std::map<std::string, Image> cache;
  const std::string key = name + "/" + method + "/" + std::to_string(seed);
  auto it = cache.find(key);
  if (it == cache.end()) it = cache.emplace(key, Rendered(name, method, seed).Combined()).first;
  return it->second;
}

class Stress : public ::testing::TestWithParam<std::string> {};

// ---------------------------------------------------------------------------------------
// Every scene by every method: finite and >= 0 (CheckedRender), and under the furnace
// bound 2 L. The image mean must be below it (the true mean is far below: the lamps are
// small, measured 0.3 % - 0.9 % of the bound); every pixel below twice the bound, the
// slack for 8 samples' noise (the largest pixel measured: 0.75 of the bound, MMLT on
// stress-grazing, whose lamp fills a few pixels). The furnace scene, whose every pixel is
// at the bound, is tested by FurnaceIsExact.
struct Bounded {
  const char* scene;
  double L;  // the largest emitted radiance
};
const Bounded kBounded[] = {
    {"stress-box", 10},            {"stress-box-scale1e-4", 10}, {"stress-box-scale1e4", 10},
    {"stress-box-offset1e5", 10},  {"stress-box-L1e-6", 1e-6},   {"stress-box-L1e6", 1e6},
    {"stress-box-tiny-lamp", 4e7}, {"stress-materials", 10},     {"stress-grazing", 100},
    {"stress-lamp-in-glass", 100}, {"stress-hidden-lamp", 1000}, {"stress-inside-box", 10},
};

TEST_P(Stress, EverySceneFiniteAndUnderFurnaceBound) {
  const std::string method = GetParam();
  for (const Bounded& b : kBounded) {
    const RenderResult& r = Rendered(b.scene, method);
    const Image& img = Combined(b.scene, method);
    const double bound = b.L / (1 - kAlbedo);
    std::printf("%-22s %-9s mean/bound %.4g  max/bound %.4g  b %.4g\n", b.scene, method.c_str(),
                MeanLum(img) / bound, MaxValue(img) / bound, r.stats.mmlt.b);
    EXPECT_LT(MeanLum(img), bound) << b.scene << " " << method;
    EXPECT_LT(MaxValue(img), 2 * bound) << b.scene << " " << method;
    // Layers are what the image is made of.
    EXPECT_EQ(r.direct.data.size(), size_t(kSize * kSize * 3)) << b.scene;
  }
}

// ---------------------------------------------------------------------------------------
// The furnace: every surface emits 1 and reflects 0.5 on both sides, so every pixel is
// E = sum_{k=0}^{max_depth} 0.5^k = 1.99609 (max_depth 8), whatever path reaches it;
// walls and block are fans with a 1e-6 sliver on each face. A leak through a sliver or
// a crack (rays that escape see nothing) or a lost or doubled term moves the mean. The
// mean's tolerance: 4 standard errors of the pixels' own spread (the pixels are the
// same value plus noise here, so their spread is the noise; MMLT's correlated noise is
// why it is 4 and not 3: measured |mean - E| / stderr at most 1.4).
TEST_P(Stress, FurnaceIsExact) {
  const std::string method = GetParam();
  const Image& img = Combined("stress-furnace", method);
  double e = 0;
  for (int k = 0; k <= kMaxDepth; ++k) e += std::pow(kAlbedo, k);
  const double m = MeanLum(img), se = MeanStderr(img);
  // Pixels far below E: a leak (a pixel whose paths escape is black). Camera-path
  // methods have none (measured 0); light tracing and MMLT spread 8 samples' worth of
  // splats unevenly, measured 10 % (lt) and 13 % (mmlt) of the pixels below E / 4.
  const double low = 1.0 - ShareAbove(img, 0.25 * e);
  const bool splats = method == "lt" || method == "mmlt" || method == "mis";
  std::printf("furnace %-9s mean %.5f (exact %.5f), stderr %.5f, z %.2f, pixels below E/4 %.4f\n", method.c_str(), m,
              e, se, (m - e) / se, low);
  EXPECT_NEAR(m, e, 4 * se) << method;
  EXPECT_LT(se, 0.05 * e) << method << ": too noisy for the test to mean anything";
  EXPECT_LT(low, splats ? 0.25 : 0.01) << method;
}

// ---------------------------------------------------------------------------------------
// The camera inside a closed opaque box in a lit room: no light reaches it, the image is
// exactly 0 (a leak through the box's edges or a self-intersection would light it). MMLT
// finds no bootstrap path with light and must write black, not NaN.
TEST_P(Stress, CameraInsideClosedBoxIsBlack) {
  const std::string method = GetParam();
  EXPECT_EQ(MaxValue(Combined("stress-inside-box", method)), 0.0) << method;
}

// ---------------------------------------------------------------------------------------
// Radiance is scale-invariant: stress-box at scale 1e-4 and 1e4 renders the scale-1
// image. Same seed, same random numbers: the difference is rounding and the ray epsilon
// (1e-4 x max(1e-3 m, |coordinate|, radius)). At scale 1e4 that epsilon scales with the
// scene and the means agree to float rounding (measured: at most 8e-8 relative over the
// six methods; bound 1e-5). At scale 1e-4 the 1e-3 m floor makes the epsilon 1e-7 m,
// 1e-3 of the room instead of 1e-4, which moves light near contacts and corners: the
// mean rises (measured +0.05 % at 512 spp of ibpt; at 8 spp +0.04 % (pt) to +0.21 % (lt,
// mis)); bound 1 %. For scale: the noise of the mean (another seed, printed) is 3e-4
// (ibpt) to 2e-2 (mmlt).
TEST_P(Stress, ScaleInvariance) {
  const std::string method = GetParam();
  const double m1 = MeanLum(Combined("stress-box", method));
  const double other = MeanLum(Combined("stress-box", method, 2));
  const double small = MeanLum(Combined("stress-box-scale1e-4", method));
  const double large = MeanLum(Combined("stress-box-scale1e4", method));
  std::printf("scale %-9s mean %.6g; scale 1e-4 %+.2e, 1e4 %+.2e relative; another seed %+.2e\n", method.c_str(), m1,
              small / m1 - 1, large / m1 - 1, other / m1 - 1);
  ASSERT_GT(m1, 0) << method;
  EXPECT_NEAR(small / m1, 1.0, 1e-2) << method << ": scale 1e-4";
  EXPECT_NEAR(large / m1, 1.0, 1e-5) << method << ": scale 1e4";
}

// Far from the origin (the scene moved by (1e5, 1e5, 1e5)): float positions there are
// 1/128 m apart, so every vertex moves by up to 4 mm. The 0.2 m lamp's sides can change
// by up to 2 x 4 mm / 0.2 m = 4 % each; in this scene its float32 area is 3.1 % larger
// (computed from the generated vertices), and the walls move too: measured +4.0 % to
// +5.8 % over the six methods. Bound: 10 %. The ray offset used to scale with |x|
// (10 m here: lt rendered black, the others 0.53-0.60 of the image); it is now 2 ulps of
// |x| where that is above 1e-4 of the scene's size.
TEST_P(Stress, FarFromOriginMatchesOrigin) {
  const std::string method = GetParam();
  const double m1 = MeanLum(Combined("stress-box", method));
  const double far = MeanLum(Combined("stress-box-offset1e5", method));
  std::printf("offset 1e5 %-9s %+.2e relative\n", method.c_str(), far / m1 - 1);
  EXPECT_NEAR(far / m1, 1.0, 0.10) << method;
}

// ---------------------------------------------------------------------------------------
// Emitters from 1e-6 to 1e6: the scene is linear in the emitted radiance, so with the same
// random numbers the images at L = 1e-6, 10 and 1e6 are the same image times 1e-7, 1 and
// 1e5, pixel by pixel up to float rounding: measured at most 7e-8 relative on the mean
// and 1.5e-6 on a pixel (MMLT; 3e-7 for the others) over the six methods. Bounds: 1e-5 on
// the mean, 1e-4 on any pixel above 1e-3 of the image's largest, 1e-5 on the ratio 1e12
// of the extremes. (MMLT's acceptance ratios are ratios of targets, which the scale
// leaves alone.)
TEST_P(Stress, EmitterRadianceRange) {
  const std::string method = GetParam();
  const Image& ref = Combined("stress-box", method);
  for (auto [name, k] : {std::pair<const char*, double>{"stress-box-L1e-6", 1e-7}, {"stress-box-L1e6", 1e5}}) {
    const Image& img = Combined(name, method);
    const double peak = MaxValue(ref);
    double worst = 0;
    for (size_t i = 0; i < ref.data.size(); ++i)
      if (ref.data[i] > 1e-3 * peak) worst = std::max(worst, std::fabs(img.data[i] / (k * ref.data[i]) - 1));
    const double ratio = MeanLum(img) / (k * MeanLum(ref));
    std::printf("radiance %-18s %-9s mean ratio - 1 %+.2e, worst pixel %.2e\n", name, method.c_str(), ratio - 1, worst);
    EXPECT_NEAR(ratio, 1.0, 1e-5) << name << " " << method;
    EXPECT_LT(worst, 1e-4) << name << " " << method;
  }
  const double r12 = MeanLum(Combined("stress-box-L1e6", method)) / MeanLum(Combined("stress-box-L1e-6", method));
  EXPECT_NEAR(r12 / 1e12, 1.0, 1e-5) << method;
}

// A lamp of 1e-8 the ceiling's area (1e-4 m square, radiance 4e7) with the power of
// stress-box's 0.2 m lamp: the same image but for the near field of the lamp, which at
// 512 spp of ibpt makes the means differ by 0.6 %. Bound: 1 % + 4 standard errors of the
// two images' means (the pixels' spread, an overestimate with the image's structure).
TEST_P(Stress, TinyEmitterMatchesSmallEmitter) {
  const std::string method = GetParam();
  const Image& ref = Combined("stress-box", method);
  const Image& tiny = Combined("stress-box-tiny-lamp", method);
  const double m = MeanLum(tiny), mr = MeanLum(ref);
  const double se = std::hypot(MeanStderr(tiny), MeanStderr(ref));
  std::printf("tiny lamp %-9s mean %.5g vs %.5g (%+.2e, stderr %.2e)\n", method.c_str(), m, mr, m / mr - 1, se / mr);
  EXPECT_NEAR(m, mr, 0.01 * mr + 4 * se) << method;
}

// ---------------------------------------------------------------------------------------
// The lamp in a closed shade with one gap: 0.15 % of its light gets out (measured against
// the open lamp), so almost every path carries nothing. Every method must find some
// light (at 8 samples: the image mean is above 0) and agree with IBPT at 64 spp: the few
// paths through the gap make an 8-sample mean noisy, measured 0.88 (selective) to 1.43
// (lt) of the reference, so the bound is a factor within 0.25 - 1.75 (it catches the
// light lost or counted twice). MMLT's normalisation b must be positive with a finite
// error (measured 0.0062 +- 0.0013), and the image carry it.
TEST_P(Stress, HiddenLampFoundByEveryMethod) {
  const std::string method = GetParam();
  static RenderResult ref = [] {
    RenderSettings st = Settings("ibpt", 99);
    st.spp = 64;
    return test::CheckedRender(ScenePath("stress-hidden-lamp"), kSize, st);
  }();
  const double mr = MeanLum(ref.Combined());
  const RenderResult& r = Rendered("stress-hidden-lamp", method);
  const double m = MeanLum(Combined("stress-hidden-lamp", method));
  std::printf("hidden lamp %-9s mean %.5g vs ibpt 64 spp %.5g (ratio %.3f); b %.4g +- %.2g, longest rejection run %ld\n",
              method.c_str(), m, mr, m / mr, r.stats.mmlt.b, r.stats.mmlt.b_stderr, r.stats.mmlt.max_rejection_run);
  ASSERT_GT(mr, 0);
  EXPECT_GT(m, 0) << method;
  EXPECT_NEAR(m / mr, 1.0, 0.75) << method;
  if (method == "mmlt" || method == "mis") {
    EXPECT_GT(r.stats.mmlt.b, 0) << method;
    EXPECT_TRUE(std::isfinite(r.stats.mmlt.b_stderr)) << method;
  }
  if (method == "mmlt") EXPECT_NEAR(m, r.stats.mmlt.b, 1e-3 * r.stats.mmlt.b);
}

INSTANTIATE_TEST_SUITE_P(Methods, Stress, ::testing::ValuesIn(kMethods),
                         [](const auto& info) { return info.param; });

}  // namespace
