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
// - stress-hidden-lamp (a lamp in a closed shade with one gap): every method finds light,
//   and at a larger budget agrees with IBPT at 1024 spp;
// - stress-materials (roughness 0, 1e-4, 1 of glossy and metal, ior 1 and 3, total
//   internal reflection, coincident patches), stress-grazing (camera 1 mm above a floor,
//   a lamp at its level) and stress-lamp-in-glass: the checks and the furnace bound;
// - every scene's image mean (but the hidden lamp's and the closed box's) at its expected
//   value, IBPT's at 2 x 64 spp, within the noise measured over seeds.
//
// The same seed and pass size give every variant the same random numbers, so two variants
// differ only by floating-point rounding and the ray epsilon, not by Monte Carlo noise: the
// bounds below are far tighter than the noise (whose size each test prints for comparison).
// The scenes and renders are made once per ctest run and shared by its test processes.
#include <gtest/gtest.h>

#include <selmlt/image.h>
#include <selmlt/render.h>

#include <algorithm>
#include <array>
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

// The stress scenes, written once per ctest run and shared by its test processes.
const std::string& StressDir() {
  static const std::string dir = test::SharedFolder("stress-scenes", [](const std::string& d) {
    std::string cmd = "python3 '" + test::SourceDir() + "/scenes/make_scenes.py' --stress '" + d + "' > /dev/null";
    int rc = std::system(cmd.c_str());
    if (rc != 0) ADD_FAILURE() << "scene generator failed (" << rc << "): " << cmd;
  });
  return dir;
}
std::string ScenePath(const std::string& name) { return StressDir() + "/" + name + "/" + name + ".gltf"; }

// Passes of a fixed size: MMLT's normalisation and the selective method's interleaving
// follow the passes, so with it every variant of a scene gets the same pass split and the
// same random numbers (the bounds below compare variants to 1e-5), on every run.
constexpr long kPassSize = 4;

RenderSettings Settings(const std::string& method, uint32_t seed) {
  RenderSettings st;
  st.method = ParseMethod(method);
  st.max_depth = kMaxDepth;
  st.seed = seed;
  st.progress = false;
  st.pass_size = kPassSize;
  if (method == "mmlt" || method == "mis") {
    st.mutations_per_pixel = 8;
    st.chains = 1024;
    st.bootstrap = 20000;
  } else if (method == "selective") {
    st.spp = 8;
    st.mask_spp = 4;
    st.mmlt_gate = RenderSettings::MmltGate::kMask;  // MMLT's part under stress too (the trial may drop it)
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

// Renders are shared between the tests: one per (scene, method, seed), made once per
// ctest run (test::CheckedRender shares them between processes) and kept here.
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

// Pixels light tracing renders in full: none in the pixel's 3x3 neighbourhood sees a
// delta surface or nothing first (G-buffer flags; a pixel beside one still sees it over
// part of its area, which light tracing leaves black).
std::vector<bool> ReachedByLightPaths(const RenderResult& r) {
  std::vector<bool> use(size_t(kSize) * kSize, true);
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= kSize || yy >= kSize) continue;
          if (r.gbuffer[size_t(yy) * kSize + xx].flags & (SL_GB_DELTA_CAMERA_VERTEX | SL_GB_MISS))
            use[size_t(y) * kSize + x] = false;
        }
  return use;
}

// The mean luminance of the pixels `use` keeps.
double MaskedMean(const Image& img, const std::vector<bool>& use) {
  double s = 0;
  long n = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      if (use[size_t(y) * img.width + x]) {
        s += Lum(img, x, y);
        ++n;
      }
  return s / double(n);
}

struct MeanAndError {
  double mean = 0, se = 0;
};

// A scene's expected image mean over the pixels `use` keeps: IBPT at 2 x 64 spp (seeds
// 99, 100, shared by the tests), with the standard error of that mean from the two
// renders' pixel differences (their noise alone, not the image's structure).
MeanAndError Expected(const std::string& name, const std::vector<bool>& use) {
  static std::map<std::string, std::pair<Image, Image>> cache;
  auto it = cache.find(name);
  if (it == cache.end()) {
    Image two[2];
    for (uint32_t i = 0; i < 2; ++i) {
      RenderSettings st = Settings("ibpt", 99 + i);
      st.spp = 64;
      two[i] = test::CheckedRender(ScenePath(name), kSize, st).Combined();
    }
    it = cache.emplace(name, std::make_pair(two[0], two[1])).first;
  }
  const Image &a = it->second.first, &b = it->second.second;
  double s = 0, d2 = 0;
  long n = 0;
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x)
      if (use[size_t(y) * kSize + x]) {
        s += 0.5 * (Lum(a, x, y) + Lum(b, x, y));
        d2 += (Lum(a, x, y) - Lum(b, x, y)) * (Lum(a, x, y) - Lum(b, x, y));
        ++n;
      }
  // Var of one render's pixel ~ d^2 / 2; of the two's mean over n pixels, d^2 / 4 / n^2.
  return {s / double(n), std::sqrt(d2 / 4) / double(n)};
}

// The relative spread (standard deviation) of an 8-sample image's mean, measured over seeds
// 1-8 (light tracing: over the pixels it reaches; the stress-box family: the largest of
// stress-box, its scale and offset variants and the tiny lamp). The images' own pixel
// spread is no measure of it: MMLT's heavy tail (a seed that finds a bright path has a
// mean 10 % high and a spread 5x its usual) makes its runs low with a small spread or high
// with a large one.
double Spread(const std::string& scene, const std::string& method) {
  //                                              pt      lt      ibpt    mmlt    mis     selective
  static const std::map<std::string, std::array<double, 6>> spread = {
      {"stress-materials",     {0.0477, 0.0225, 0.0290, 0.0625, 0.0622, 0.0533}},
      {"stress-grazing",       {0.159,  0,      0.112,  0.173,  0.175,  0.0969}},
      {"stress-lamp-in-glass", {0.0368, 0.0215, 0.0193, 0.108,  0.108,  0.0389}},
      {"box",                  {0.0071, 0.0163, 0.0064, 0.0215, 0.0205, 0.0110}}};
  auto it = spread.find(scene);
  if (it == spread.end()) it = spread.find("box");
  const size_t m = size_t(std::find(kMethods.begin(), kMethods.end(), method) - kMethods.begin());
  return it->second.at(m);
}

class Stress : public ::testing::TestWithParam<std::string> {};

// ---------------------------------------------------------------------------------------
// Every scene by every method: finite and >= 0 (CheckedRender), and under the furnace
// bound 2 L. The image mean must be below it (the true mean is far below: the lamps are
// small, measured 0.3 % - 0.9 % of the bound); every pixel below twice the bound, the
// slack for 8 samples' noise (the largest pixel measured: 0.75 of the bound, MMLT on
// stress-grazing, whose lamp fills a few pixels). The furnace scene, whose every pixel is
// at the bound, is tested by FurnaceIsExact.
// And the image mean at its expected value, IBPT's at 2 x 64 spp, within 4.5 standard
// deviations (Spread, with the reference's own; false failures about 1e-5 per check for a
// normal mean): it fails an energy error of 3 % (pt, ibpt on stress-box) to 10 % (mmlt)
// there (planted: x1.05 fails pt, x1.12 mmlt, z 6-7), where the furnace bound failed only
// a 100x one; measured |z| at most 2.2 at the seed used. Light tracing over the pixels it
// can reach; not on stress-grazing, whose floor's roughness-0 metal and 1e-4 glossy strips
// show the lamp through lobes light paths practically never reach (measured 0.514 of the
// reference at every seed, no pixel flagged delta); not the hidden lamp (its own test)
// nor the inside of the box (exactly black, checked here).
struct Bounded {
  const char* scene;
  double L;        // the largest emitted radiance
  bool expected;   // the mean is held to its expected value
};
const Bounded kBounded[] = {
    {"stress-box", 10, true},           {"stress-box-scale1e-4", 10, true}, {"stress-box-scale1e4", 10, true},
    {"stress-box-offset1e5", 10, true}, {"stress-box-L1e-6", 1e-6, true},   {"stress-box-L1e6", 1e6, true},
    {"stress-box-tiny-lamp", 4e7, true}, {"stress-materials", 10, true},    {"stress-grazing", 100, true},
    {"stress-lamp-in-glass", 100, true}, {"stress-hidden-lamp", 1000, false}, {"stress-inside-box", 10, false},
};

TEST_P(Stress, EverySceneFiniteUnderFurnaceBoundAndAtItsExpectedValue) {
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
    if (!b.expected || (method == "lt" && std::string(b.scene) == "stress-grazing")) continue;
    const std::vector<bool> use = method == "lt" ? ReachedByLightPaths(r) : std::vector<bool>(kSize * kSize, true);
    const double m = MaskedMean(img, use);
    const MeanAndError e = Expected(b.scene, use);
    const double spread = Spread(b.scene, method) * e.mean;
    const double z = (m - e.mean) / std::hypot(spread, e.se);
    std::printf("%-22s %-9s mean %.5g vs expected %.5g (ratio %.4f, spread %.2g and %.2g): z %.2f\n", b.scene,
                method.c_str(), m, e.mean, m / e.mean, spread / e.mean, e.se / e.mean, z);
    EXPECT_LT(std::fabs(z), 4.5) << b.scene << " " << method;
  }
  // The camera inside a closed opaque box in a lit room: no light reaches it, the image is
  // exactly 0 (a leak through the box's edges or a self-intersection would light it). MMLT
  // finds no bootstrap path with light and must write black, not NaN.
  EXPECT_EQ(MaxValue(Combined("stress-inside-box", method)), 0.0) << method;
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
// Radiance is scale-invariant: stress-box at scale 1e-4 and 1e4 renders the scale-1
// image. Same seed, same random numbers: the difference is rounding and the ray epsilon
// (1e-4 x max(1e-3 m, |coordinate|, radius)). At scale 1e4 that epsilon scales with the
// scene and the means agree to float rounding (measured: at most 8e-8 relative over the
// six methods; bound 1e-5; with passes sized by time the selective method's came out 1e-4
// apart under load). At scale 1e-4 the 1e-3 m floor makes the epsilon 1e-7 m,
// 1e-3 of the room instead of 1e-4, which moves light near contacts and corners: the
// mean rises (measured +0.05 % at 512 spp of ibpt; at 8 spp +0.04 % (pt) to +0.21 % (lt,
// mis)); bound 1 %. For scale: the noise of the mean (another seed, printed) is 3e-4
// (ibpt) to 2e-2 (mmlt).
void ScaleInvariance(const std::string& method) {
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
void FarFromOriginMatchesOrigin(const std::string& method) {
  const double m1 = MeanLum(Combined("stress-box", method));
  const double far = MeanLum(Combined("stress-box-offset1e5", method));
  std::printf("offset 1e5 %-9s %+.2e relative\n", method.c_str(), far / m1 - 1);
  EXPECT_NEAR(far / m1, 1.0, 0.10) << method;
}

// ---------------------------------------------------------------------------------------
// Emitters from 1e-6 to 1e6: the scene is linear in the emitted radiance, so with the same
// random numbers the images at L = 1e-6, 10 and 1e6 are the same image times 1e-7, 1 and
// 1e5, pixel by pixel up to float rounding: measured at most 4e-8 relative on the mean
// and 9e-7 on a pixel (MMLT; 3e-7 for the others) over the six methods (with passes sized
// by time instead of kPassSize, MMLT's split per variant differed: 9e-5 and 0.49 seen
// under load). Bounds: 1e-5 on
// the mean, 1e-4 on any pixel above 1e-3 of the image's largest, 1e-5 on the ratio 1e12
// of the extremes. (MMLT's acceptance ratios are ratios of targets, which the scale
// leaves alone.)
void EmitterRadianceRange(const std::string& method) {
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
// 512 spp of ibpt makes the means differ by 0.6 % (at 8 spp over seeds 1-8: -0.75 % pt,
// -0.81 % ibpt). With the same seed the two images share their random numbers, so their
// means' difference varies over seeds by far less than either mean: measured 0.27 % (pt,
// ibpt), 1.55 % (lt, whose light paths start on the other lamp), 0.52 % (mmlt), 0.59 %
// (mis), 0.77 % (selective). Bound: 1 % + 4.5 of those (it was 1 % + 4 standard errors of
// each image's pixels, 9-17 %).
void TinyEmitterMatchesSmallEmitter(const std::string& method) {
  static const std::map<std::string, double> spread = {{"pt", 0.0028},   {"lt", 0.0155},  {"ibpt", 0.0027},
                                                       {"mmlt", 0.0052}, {"mis", 0.0059}, {"selective", 0.0077}};
  const Image& ref = Combined("stress-box", method);
  const Image& tiny = Combined("stress-box-tiny-lamp", method);
  const double m = MeanLum(tiny), mr = MeanLum(ref);
  const double bound = 0.01 + 4.5 * spread.at(method);
  std::printf("tiny lamp %-9s mean %.5g vs %.5g (%+.2e, bound %.2e)\n", method.c_str(), m, mr, m / mr - 1, bound);
  EXPECT_NEAR(m / mr, 1.0, bound) << method;
}

// ---------------------------------------------------------------------------------------
// One test (so one process: ctest starts each in its own) per method for the checks on
// the stress-box family, which share its renders.
TEST_P(Stress, StressBoxVariantsRenderTheStressBoxImage) {
  const std::string method = GetParam();
  {
    SCOPED_TRACE("scale invariance");
    ScaleInvariance(method);
  }
  {
    SCOPED_TRACE("far from the origin");
    FarFromOriginMatchesOrigin(method);
  }
  {
    SCOPED_TRACE("emitter radiance range");
    EmitterRadianceRange(method);
  }
  {
    SCOPED_TRACE("tiny emitter");
    TinyEmitterMatchesSmallEmitter(method);
  }
}

// ---------------------------------------------------------------------------------------
// The lamp in a closed shade with one gap: 0.15 % of its light gets out (measured against
// the open lamp), so almost every path carries nothing. Every method must find some light
// at the stress budget (8 samples: the image mean is above 0), and agree with IBPT at 1024
// spp at a budget where its mean's noise allows a bound: at 8 samples the relative spread
// of the mean over seeds is 22-24 % (lt, ibpt, mmlt) and 162 % (pt, which must find the gap
// from outside). At the budgets below the spread measured over 10 seeds is 14.6 % (pt, 512
// spp), 6.3 % (lt, 64), 5.6 % (ibpt, 64), 9.8 % (mmlt and mis, 64 mutations per pixel with a
// bootstrap of 200,000: the image mean is b, and the bootstrap's and the large steps'
// samples rarely pass the gap) and 6.7 % (selective, 64 + 64); the bound is 4.5 of those
// (with the reference's own 1.4 %), so light lost or counted twice, or a 30-65 % error,
// fails. MMLT's normalisation b must be positive with a finite error, and the image carry it.
double HiddenLampSpread(const std::string& method) {
  const std::map<std::string, double> spread = {{"pt", 0.146},  {"lt", 0.063},  {"ibpt", 0.056},
                                                {"mmlt", 0.098}, {"mis", 0.098}, {"selective", 0.067}};
  return spread.at(method);
}
RenderSettings HiddenLampSettings(const std::string& method) {
  RenderSettings st = Settings(method, 1);
  st.pass_size = 16;
  if (method == "pt") st.spp = 512;
  else if (st.spp > 0) st.spp = 64;
  if (st.mutations_per_pixel > 0) {
    st.mutations_per_pixel = 64;
    st.bootstrap = 200000;
  }
  if (method == "selective") st.mask_spp = 32;
  return st;
}

TEST_P(Stress, HiddenLampFoundByEveryMethod) {
  const std::string method = GetParam();
  RenderSettings ref_settings = Settings("ibpt", 99);
  ref_settings.spp = 1024;
  const double mr = MeanLum(test::CheckedRender(ScenePath("stress-hidden-lamp"), kSize, ref_settings).Combined());
  ASSERT_GT(mr, 0);
  EXPECT_GT(MeanLum(Combined("stress-hidden-lamp", method)), 0) << method << " at 8 samples";
  const RenderResult r = test::CheckedRender(ScenePath("stress-hidden-lamp"), kSize, HiddenLampSettings(method));
  const double m = MeanLum(r.Combined());
  const double bound = 4.5 * std::hypot(HiddenLampSpread(method), 0.014);
  std::printf("hidden lamp %-9s mean %.5g vs ibpt 1024 spp %.5g (ratio %.3f, bound 1 +- %.2f); b %.4g +- %.2g, "
              "longest rejection run %ld\n",
              method.c_str(), m, mr, m / mr, bound, r.stats.mmlt.b, r.stats.mmlt.b_stderr,
              r.stats.mmlt.max_rejection_run);
  EXPECT_NEAR(m / mr, 1.0, bound) << method;
  if (method == "mmlt" || method == "mis") {
    EXPECT_GT(r.stats.mmlt.b, 0) << method;
    EXPECT_TRUE(std::isfinite(r.stats.mmlt.b_stderr)) << method;
  }
  if (method == "mmlt") EXPECT_NEAR(m, r.stats.mmlt.b, 1e-3 * r.stats.mmlt.b);
}

// The CLI's default, the selective method with --omc auto (the suite's "selective" runs
// RenderSettings' ibpt): its trial, the trial renders kept in the image and whichever
// method it chose, on every stress scene: finite (CheckedRender), under the furnace bound
// as above, and the furnace exact (its tolerance as FurnaceIsExact's). The expected-value
// check needs this variant's spread over seeds, not measured.
TEST(StressOmcAuto, EverySceneFiniteUnderFurnaceBoundAndTheFurnaceExact) {
  RenderSettings st = Settings("selective", 1);
  st.omc = OmcMethod::kAuto;
  for (const Bounded& b : kBounded) {
    const RenderResult r = test::CheckedRender(ScenePath(b.scene), kSize, st);
    const Image img = r.Combined();
    const double bound = b.L / (1 - kAlbedo);
    std::printf("%-22s auto chose %-4s mean/bound %.4g  max/bound %.4g\n", b.scene, r.stats.selective.omc.c_str(),
                MeanLum(img) / bound, MaxValue(img) / bound);
    EXPECT_TRUE(r.stats.selective.omc == "pt" || r.stats.selective.omc == "ibpt") << b.scene << ": " << r.stats.selective.omc;
    EXPECT_LT(MeanLum(img), bound) << b.scene;
    EXPECT_LT(MaxValue(img), 2 * bound) << b.scene;
  }
  const Image furnace = test::CheckedRender(ScenePath("stress-furnace"), kSize, st).Combined();
  double e = 0;
  for (int k = 0; k <= kMaxDepth; ++k) e += std::pow(kAlbedo, k);
  const double m = MeanLum(furnace), se = MeanStderr(furnace);
  std::printf("furnace auto mean %.5f (exact %.5f), stderr %.5f, z %.2f\n", m, e, se, (m - e) / se);
  EXPECT_NEAR(m, e, 4 * se);
  EXPECT_LT(se, 0.05 * e) << "too noisy for the test to mean anything";
  EXPECT_LT(1.0 - ShareAbove(furnace, 0.25 * e), 0.01);
}

INSTANTIATE_TEST_SUITE_P(Methods, Stress, ::testing::ValuesIn(kMethods),
                         [](const auto& info) { return info.param; });

}  // namespace
