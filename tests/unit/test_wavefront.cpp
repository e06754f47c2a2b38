// The wavefront kernels (SELMLT_KERNELS, src/render/wavefront.h, mmlt_wavefront.h) against
// the megakernels (pt, lt, ibpt; mmlt, mis, selective).
// Both run the same path steps (integrators/camera_path.h) on the same sample-source
// dimensions, so at one seed every path is the same path: the images agree pixel by
// pixel to float rounding (measured: at most 2e-7 relative; the sums are only grouped
// differently), not merely in distribution. A wavefront that lost a contribution, a
// bounce, a shadow ray or a sample would miss by far more than the 1e-5 allowed here.
// MMLT's chains take the same steps (integrators/mmlt_chain.h) in both designs: the same
// acceptances, the same image to the splats' float rounding.
#include <gtest/gtest.h>

#include <selmlt/render.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>

#include "checked_render.h"
#include "cl/program.h"
#include "scene_builder.h"
#include "test_support.h"

using namespace selmlt;

namespace {

// Sets an environment variable for one scope (the knobs are read at render time).
struct ScopedEnv {
  ScopedEnv(const char* name, const std::string& value) : name_(name) {
    const char* old = std::getenv(name);
    had_ = old != nullptr;
    if (had_) old_ = old;
    setenv(name, value.c_str(), 1);
  }
  ~ScopedEnv() {
    if (had_)
      setenv(name_, old_.c_str(), 1);
    else
      unsetenv(name_);
  }
  const char* name_;
  bool had_ = false;
  std::string old_;
};

std::string ScenePath(const std::string& rel) { return test::SourceDir() + "/scenes/" + rel; }

RenderResult RenderWith(const std::string& design, const std::string& scene, const std::string& method, int size,
                        long spp, uint32_t seed, const std::string& wave_paths = "", const test::SceneEdit& edit = nullptr) {
  ScopedEnv kernels("SELMLT_KERNELS", design);
  ScopedEnv waves("SELMLT_WAVEFRONT_PATHS", wave_paths.empty() ? std::string("262144") : wave_paths);
  RenderSettings st;
  st.method = ParseMethod(method);
  st.spp = spp;
  st.seed = seed;
  st.progress = false;
  return test::CheckedRender(scene, size, st, edit);  // also: no NaN, Inf or negative value anywhere
}

// Pixel by pixel, both layers: |a - b| <= tol max(|a|, |b|) + 1e-7. Returns the largest
// relative difference seen, for the log.
double ExpectSameImage(const RenderResult& a, const RenderResult& b, const std::string& what, double tol = 1e-5) {
  double worst = 0;
  size_t bad = 0, nonzero = 0;
  for (int layer = 0; layer < 2; ++layer) {
    const Image& x = layer == 0 ? a.direct : a.indirect;
    const Image& y = layer == 0 ? b.direct : b.indirect;
    EXPECT_EQ(x.data.size(), y.data.size());
    for (size_t i = 0; i < std::min(x.data.size(), y.data.size()); ++i) {
      const double u = x.data[i], v = y.data[i], m = std::max(std::fabs(u), std::fabs(v));
      nonzero += m > 0;
      if (std::fabs(u - v) > tol * m + 1e-7) ++bad;
      if (m > 0) worst = std::max(worst, std::fabs(u - v) / m);
    }
  }
  EXPECT_EQ(bad, 0u) << what << ": pixels apart by more than float rounding (largest relative difference " << worst
                     << ")";
  // A comparison of two black images would prove nothing.
  EXPECT_GT(nonzero, a.direct.data.size() / 2) << what;
  EXPECT_EQ(a.stats.spp, b.stats.spp) << what;
  std::printf("%s: largest relative difference %.3g\n", what.c_str(), worst);
  return worst;
}

}  // namespace

TEST(Wavefront, ProgramsBuildInEveryVariant) {
  setenv("SELMLT_CACHE_DIR", test::TempDir().c_str(), 1);
  DeviceContext dc(ChooseDevice(""));
  const std::string all =
      "-DSL_FEATURE_TEXTURES -DSL_FEATURE_NORMAL_MAPS -DSL_FEATURE_TRANSMISSION -DSL_FEATURE_VOLUME "
      "-DSL_FEATURE_CLEARCOAT -DSL_FEATURE_PUNCTUAL_LIGHTS -DSL_FEATURE_ALPHA_MASK -DSL_FEATURE_ENVIRONMENT "
      "-DSL_FEATURE_SPECULAR -DSL_FEATURE_METAL -DSL_FEATURE_THIN_SHADES -DSL_FEATURE_ENV_MAP -DSL_FEATURE_ANISOTROPY "
      "-DSL_FEATURE_SHEEN -DSL_FEATURE_DISPERSION";
  // The layout is independent of the features: the leanest variant in one, the fullest in
  // the other (the renders below build the scenes' own variants in both).
  // SL_WF_IBPT: the same programs as IBPT's camera and light waves.
  // Whether a variant compiles is the front end's answer; without LLVM's optimiser a cold build takes 3.2 s of CPU, not 7.4.
  const std::string no_opt = " -cl-opt-disable";
  for (const char* file : {"wavefront/pt.cl", "wavefront/lt.cl"})
    for (const std::string& opts : {std::string("-DSL_SOURCE_HASH"), all + " -DSL_SOURCE_HASH -DSL_WF_SOA",
                                     std::string("-DSL_SOURCE_HASH -DSL_WF_IBPT"),
                                     all + " -DSL_SOURCE_HASH -DSL_WF_SOA -DSL_WF_IBPT"})
      EXPECT_NO_THROW(BuildProgram(dc, file, opts + no_opt)) << file << " " << opts;
  const std::string mmlt = "-DSL_SOURCE_PSS -DSL_WF_IBPT -DSL_WF_MMLT";
  for (const std::string& opts : {mmlt, all + " " + mmlt + " -DSL_WF_SOA"})
    EXPECT_NO_THROW(BuildProgram(dc, "wavefront/mmlt.cl", opts + no_opt)) << opts;
  // Built any other way it refuses to compile, naming what it needs.
  try {
    BuildProgram(dc, "wavefront/mmlt.cl", "-DSL_SOURCE_HASH -DSL_WF_IBPT" + no_opt);
    ADD_FAILURE() << "wavefront/mmlt.cl built with the hash source";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("SL_SOURCE_PSS"), std::string::npos) << e.what();
  }
  unsetenv("SELMLT_CACHE_DIR");
}

TEST(Wavefront, BadKnobIsRefusedInOneLine) {
  test::CliRun r = test::RunSelmlt("render " + ScenePath("cornell-box/cornell-box.gltf") + " -o " + test::TempDir() +
                                       "/x.exr --spp 1 --width 8 --height 8 --no-progress",
                                   "SELMLT_KERNELS=wavefronts");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("SELMLT_KERNELS=wavefronts: megakernel, wavefront, wavefront-aos or wavefront-soa"),
            std::string::npos)
      << r.err;
  // Every method with a wavefront form reads the knob.
  for (const char* method : {"lt", "ibpt", "mmlt", "mis", "selective"}) {
    const std::string m = method;
    const std::string budget = m == "lt" || m == "ibpt" ? "--spp 1" : m == "selective" ? "--spp 16" : "--mutations-per-pixel 1";
    r = test::RunSelmlt("render " + ScenePath("cornell-box/cornell-box.gltf") + " -o " + test::TempDir() + "/x.exr " +
                            budget + " --width 8 --height 8 --no-progress --method " + method,
                        "SELMLT_KERNELS=wavefronts");
    EXPECT_EQ(r.code, 2) << method << ": " << r.err;
    EXPECT_NE(r.err.find("SELMLT_KERNELS=wavefronts"), std::string::npos) << method << ": " << r.err;
  }
  r = test::RunSelmlt("render " + ScenePath("cornell-box/cornell-box.gltf") + " -o " + test::TempDir() +
                          "/x.exr --spp 1 --width 8 --height 8 --no-progress",
                      "SELMLT_KERNELS=wavefront SELMLT_WAVEFRONT_PATHS=3");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("SELMLT_WAVEFRONT_PATHS=3"), std::string::npos) << r.err;
  // A number with anything after it is not a number.
  r = test::RunSelmlt("render " + ScenePath("cornell-box/cornell-box.gltf") + " -o " + test::TempDir() +
                          "/x.exr --spp 1 --width 8 --height 8 --no-progress",
                      "SELMLT_KERNELS=wavefront SELMLT_WAVEFRONT_PATHS=1000abc");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("SELMLT_WAVEFRONT_PATHS=1000abc"), std::string::npos) << r.err;
}

// Cornell box (diffuse and glossy), the glass torus (refraction, delta lobes) and the
// water pool (absorbing volume): both layouts, one wave holding every sample.
TEST(Wavefront, PathTracingMatchesTheMegakernelAtOneSeed) {
  for (const char* scene : {"cornell-box/cornell-box.gltf", "glass-torus/glass-torus.gltf", "water-pool/water-pool.gltf"}) {
    RenderResult mega = RenderWith("megakernel", ScenePath(scene), "pt", 48, 6, 11);
    for (const char* design : {"wavefront-aos", "wavefront-soa"})
      ExpectSameImage(mega, RenderWith(design, ScenePath(scene), "pt", 48, 6, 11), std::string(scene) + " pt " + design);
  }
}

// Next-event rays that cross thin walls (queued with the walls they may cross): a point
// light in a glass lantern, which lights the box only through them.
TEST(Wavefront, PathTracingThroughThinWallsMatchesTheMegakernel) {
  const std::string scene = ScenePath("cornell-box/cornell-box.gltf");
  const test::SceneEdit lantern = [](Scene& s) {
    const float c[3] = {-0.1f, 0.7f, 0.1f}, tint[3] = {0.9f, 0.8f, 0.7f};
    s.lights.clear();  // the ceiling lamp stays as a surface, dark, so that only the lantern lights the box
    for (TriangleInfo& t : s.triangle_info) t.light = -1;
    test::AddThinGlassLantern(s, c, 0.08f, tint, 1.5f, 0.2f, 30.0f);
  };
  RenderResult mega = RenderWith("megakernel", scene, "pt", 48, 6, 11, "", lantern);
  ExpectSameImage(mega, RenderWith("wavefront-aos", scene, "pt", 48, 6, 11, "", lantern), "lantern pt wavefront-aos");
}

// Waves smaller than the image: pixel ranges of one sample each, the last one partial.
TEST(Wavefront, PathTracingInManyWavesMatchesToo) {
  const std::string scene = ScenePath("glass-torus/glass-torus.gltf");
  RenderResult mega = RenderWith("megakernel", scene, "pt", 40, 3, 4);
  ExpectSameImage(mega, RenderWith("wavefront", scene, "pt", 40, 3, 4, "1000"), "glass torus pt, waves of 1000 paths");
}

// Light tracing splats with atomic float adds in both designs, in an order that changes
// from run to run: the sums then differ in their last bits (measured: 1e-6 relative at
// most between two megakernel runs), hence 1e-4 here, still far below what one lost
// connection (a whole path's contribution to its pixel) would change.
TEST(Wavefront, LightTracingMatchesTheMegakernelAtOneSeed) {
  for (const char* scene : {"cornell-box/cornell-box.gltf", "glass-torus/glass-torus.gltf"}) {
    RenderResult mega = RenderWith("megakernel", ScenePath(scene), "lt", 48, 6, 11);
    for (const char* design : {"wavefront-aos", "wavefront-soa"})
      ExpectSameImage(mega, RenderWith(design, ScenePath(scene), "lt", 48, 6, 11), std::string(scene) + " lt " + design,
                      1e-4);
  }
  RenderResult mega = RenderWith("megakernel", ScenePath("glass-torus/glass-torus.gltf"), "lt", 40, 8, 4);
  ExpectSameImage(mega, RenderWith("wavefront", ScenePath("glass-torus/glass-torus.gltf"), "lt", 40, 8, 4, "1000"),
                  "glass torus lt, waves of 1000 paths", 1e-4);
}

// IBPT: a camera wave and a light wave over the same pixel samples (src/render/wavefront.cpp)
// against ibpt_render's camera and light sub-paths, every contribution MIS-weighted against
// the other side's strategies. Half the image's light comes through the splats, added
// atomically in both designs: LT's tolerance. A weight computed from a wrong or stale MIS
// field (the state the waves carry beyond PT's and LT's) would move most pixels by far
// more; the glass torus adds delta vertices on both sides (pseudo pdfs, y1_delta).
TEST(Wavefront, IbptMatchesTheMegakernelAtOneSeed) {
  for (const char* scene : {"cornell-box/cornell-box.gltf", "glass-torus/glass-torus.gltf"}) {
    RenderResult mega = RenderWith("megakernel", ScenePath(scene), "ibpt", 48, 6, 11);
    for (const char* design : {"wavefront-aos", "wavefront-soa"})
      ExpectSameImage(mega, RenderWith(design, ScenePath(scene), "ibpt", 48, 6, 11),
                      std::string(scene) + " ibpt " + design, 1e-4);
  }
}

// KHR_materials_dispersion: the glass torus with a wavelength per sample, which the stages
// draw again where they need it and whose colour weight a path takes once (the flag its
// state carries). A stage that lost the flag would weigh a path twice; one that read
// another dimension, refract at another wavelength.
TEST(Wavefront, DispersionMatchesTheMegakernelAtOneSeed) {
  const std::string scene = ScenePath("glass-torus/glass-torus.gltf");
  const test::SceneEdit dispersive = [](Scene& s) { test::MakeGlassDispersive(s, 3.0f); };
  // IBPT: its camera wave and light wave are the PT and LT stages, built with the MIS state.
  RenderResult mega = RenderWith("megakernel", scene, "ibpt", 48, 6, 11, "", dispersive);
  ExpectSameImage(mega, RenderWith("wavefront-aos", scene, "ibpt", 48, 6, 11, "", dispersive),
                  "dispersive glass torus ibpt", 1e-4);
}

// Waves of 1000 paths: many camera and light waves per pass, the last ones partial, the
// two kinds taking turns in the same buffers.
TEST(Wavefront, IbptInManyWavesMatchesToo) {
  const std::string scene = ScenePath("glass-torus/glass-torus.gltf");
  RenderResult mega = RenderWith("megakernel", scene, "ibpt", 40, 3, 4);
  ExpectSameImage(mega, RenderWith("wavefront", scene, "ibpt", 40, 3, 4, "1000"),
                  "glass torus ibpt, waves of 1000 paths", 1e-4);
}

// MMLT (mmlt, mis, selective's MMLT half) with a given number of mutations per pixel.
// One pass after the first (pass_seconds large): the chains of a length with a share
// below one chain make a random number of mutations per launch, so the comparisons need
// the same launches in both designs.
RenderResult RenderMmltWith(const std::string& design, const std::string& scene, const std::string& method, int size,
                            double mpp, uint32_t seed, const test::SceneEdit& edit = nullptr) {
  ScopedEnv kernels("SELMLT_KERNELS", design);
  RenderSettings st;
  st.method = ParseMethod(method);
  st.mutations_per_pixel = mpp;
  st.seed = seed;
  st.progress = false;
  st.pass_seconds = 1e4;
  st.max_depth = 6;
  st.mask.rule = MaskRule::kPaper;  // selective: hard pixels on the torus at any seed, so MMLT runs
  return test::CheckedRender(scene, size, st, edit);
}

// The chains' statistics, which a lost, repeated or reordered mutation would change.
void ExpectSameChains(const RenderResult& a, const RenderResult& b, const std::string& what) {
  const RenderStats::Mmlt &x = a.stats.mmlt, &y = b.stats.mmlt;
  EXPECT_GT(x.chains, 100) << what;
  EXPECT_EQ(x.chains, y.chains) << what;
  EXPECT_EQ(x.b_samples, y.b_samples) << what;  // as many large steps
  EXPECT_DOUBLE_EQ(x.large_acceptance, y.large_acceptance) << what;
  EXPECT_DOUBLE_EQ(x.small_acceptance, y.small_acceptance) << what;
  EXPECT_EQ(x.max_rejection_run, y.max_rejection_run) << what;
  EXPECT_EQ(y.nonfinite_chain_values, 0u) << what;
  EXPECT_NEAR(x.b, y.b, 1e-6 * x.b) << what;
}

// Wavefront MMLT (kernels/wavefront/mmlt.cl) takes the megakernel's steps: every chain
// makes the same proposals and the same decisions, so the chains' statistics are equal and
// the films differ only in the order of their atomic sums (the LT tolerance). A stage
// that read a coordinate the megakernel does not (or missed one) would move the chain to
// other numbers and change the acceptances; a lost or doubled splat, the image. The
// Cornell box has glossy and diffuse paths; the glass torus delta lobes on both sides
// (the light strategy's pseudo pdfs) and the light strategy's length-1 paths, and here
// dispersive glass (the wavelength one more coordinate of the chains, integrators/dispersion.h).
TEST(Wavefront, MmltRunsTheMegakernelsChainsAtOneSeed) {
  const test::SceneEdit dispersive = [](Scene& s) { test::MakeGlassDispersive(s, 3.0f); };
  for (const char* scene : {"cornell-box/cornell-box.gltf", "glass-torus/glass-torus.gltf"}) {
    const test::SceneEdit edit = std::string(scene).find("torus") != std::string::npos ? dispersive : nullptr;
    RenderResult mega = RenderMmltWith("megakernel", ScenePath(scene), "mmlt", 40, 24, 5, edit);
    for (const char* design : {"wavefront-aos", "wavefront-soa"}) {
      const std::string what = std::string(scene) + " mmlt " + design;
      RenderResult wf = RenderMmltWith(design, ScenePath(scene), "mmlt", 40, 24, 5, edit);
      ExpectSameChains(mega, wf, what);
      ExpectSameImage(mega, wf, what, 1e-4);
    }
  }
}

// Kelemen's combination (the large steps splatted a second time, weights from
// length_mis) and the selective method, whose MMLT half splats its odd chains apart
// (two half-images) and renders only the mask's pixels.
TEST(Wavefront, MisAndSelectiveRunTheMegakernelsChainsToo) {
  const std::string scene = ScenePath("glass-torus/glass-torus.gltf");
  for (const char* method : {"mis", "selective"}) {
    RenderResult mega = RenderMmltWith("megakernel", scene, method, 40, 24, 8);
    RenderResult wf = RenderMmltWith("wavefront", scene, method, 40, 24, 8);
    ExpectSameChains(mega, wf, method);
    ExpectSameImage(mega, wf, method, 1e-4);
  }
}

// A different seed is a different image: the comparisons above can fail.
TEST(Wavefront, AnotherSeedIsFarApart) {
  const std::string scene = ScenePath("cornell-box/cornell-box.gltf");
  for (const char* method : {"pt", "ibpt", "mmlt"}) {
    const bool mmlt = std::string(method) == "mmlt";
    RenderResult a = mmlt ? RenderMmltWith("megakernel", scene, method, 32, 16, 1) : RenderWith("megakernel", scene, method, 32, 2, 1);
    RenderResult b = mmlt ? RenderMmltWith("wavefront", scene, method, 32, 16, 2) : RenderWith("wavefront", scene, method, 32, 2, 2);
    size_t apart = 0;
    for (size_t i = 0; i < a.indirect.data.size(); ++i)
      apart += std::fabs(a.indirect.data[i] - b.indirect.data[i]) > 1e-3 * std::fabs(a.indirect.data[i]) + 1e-7;
    EXPECT_GT(apart, a.indirect.data.size() / 2) << method;
  }
}

// The layouts differ only in where a field lies: the same numbers, bit for bit.
TEST(Wavefront, LayoutsGiveIdenticalImages) {
  const std::string scene = ScenePath("glass-torus/glass-torus.gltf");
  RenderResult aos = RenderWith("wavefront-aos", scene, "pt", 32, 2, 9);
  RenderResult soa = RenderWith("wavefront-soa", scene, "pt", 32, 2, 9);
  EXPECT_EQ(aos.direct.data, soa.direct.data);
  EXPECT_EQ(aos.indirect.data, soa.indirect.data);
}
