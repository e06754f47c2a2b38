// The selective method (METHOD.md, Algorithm 1) against IBPT, an independent estimator of
// the same image: with any mask the composite D + I_omc (1 - alpha) + I_mmlt, and the
// binary selection, must converge to the image. Renders several times with different
// seeds and compares 4x4 block means by their spread over the runs (tests/support/
// agreement.h; the selective image carries MMLT's correlated, heavy-tailed noise where
// alpha = 1).
#include <gtest/gtest.h>

#include <selmlt/image.h>
#include <selmlt/render.h>
#include <selmlt/scene.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <cstdio>
#include <functional>
#include <map>
#include <utility>

#include "agreement.h"
#include "checked_render.h"
#include "test_support.h"

using namespace selmlt;
using namespace selmlt::test;

namespace {

constexpr int kSelectiveRuns = 6;
constexpr int kSize = 64;
constexpr int kMaxDepth = 8;

std::string CornellBox() { return SourceDir() + "/scenes/cornell-box/cornell-box.gltf"; }
std::string CornellBoxSphere() { return SharedDir() + "/scenes/conv-CornellBox-Sphere/CornellBox-Sphere.gltf"; }

SettingsEdit Selective(long spp, double mpp, const SettingsEdit& more = nullptr) {
  return [=](RenderSettings& st) {
    st.spp = spp;
    st.mask_spp = 8;
    st.mutations_per_pixel = mpp;
    st.chains = 4096;
    // MMLT's part of the composite is what these tests check: it runs wherever the mask
    // says (the trial, which may drop it, has a test of its own below).
    st.mmlt_gate = RenderSettings::MmltGate::kMask;
    if (more) more(st);
  };
}

Runs RenderSelective(const std::string& path, const SettingsEdit& settings, uint32_t seed, int max_depth = kMaxDepth) {
  return RenderRuns(path, kSize, "selective", settings, seed, kSelectiveRuns, nullptr, max_depth);
}
// The IBPT reference, shared with the MMLT tests that render the same (agreement.h).
Runs RenderIbpt(const std::string& path, long spp, int max_depth = kMaxDepth) {
  return IbptReference(path, kSize, spp, max_depth);
}

// The share of pixels with alpha = 1 in a run's mask.
double HardShare(const RenderResult& r) {
  size_t hard = 0;
  for (float a : r.mask.alpha) hard += a >= 1.0f;
  return double(hard) / double(r.mask.alpha.size());
}

// Every object of the Cornell box whose node name contains "block" (the scene's blocks are
// "short-block" and "tall-block") goes to MMLT, everything else to IBPT: a mask with a known
// shape, so that both parts of the composite and their border are exercised.
SettingsEdit BlocksToMcmc(const std::string& composite) {
  return [=](RenderSettings& st) {
    Scene s = LoadScene(CornellBox(), LoadOptions{});
    for (const ObjectInfo& o : s.objects) st.overrides.push_back({o.name, o.name.find("block") != std::string::npos});
    st.composite = ParseComposite(composite);
    st.mmlt_everywhere_share = 1.0;
  };
}

// The mean over the runs of a per-run statistic, and the variance of that mean.
std::pair<double, double> MeanOverRuns(const Runs& runs, const std::function<double(const RenderResult&)>& f) {
  double m = 0, v = 0, k = double(runs.r.size());
  for (const RenderResult& r : runs.r) m += f(r) / k;
  for (const RenderResult& r : runs.r) v += (f(r) - m) * (f(r) - m) / (k - 1) / k;
  return {m, v};
}

}  // namespace

// A known mask (the two blocks to MMLT, the rest to IBPT): the blend and the binary
// composite both converge to IBPT's image, and pixels pairs across the mask's border
// carry the image's light there (no seam).
TEST(SelectiveAgrees, CornellBoxBlendAndBinaryWithAKnownMask) {
  Runs ibpt = RenderIbpt(CornellBox(), 64);
  for (const char* composite : {"blend", "binary"}) {
    Runs sel = RenderSelective(CornellBox(), Selective(32, 256, BlocksToMcmc(composite)), 21);
    for (const RenderResult& r : sel.r) {
      EXPECT_EQ(r.stats.selective.decision, "selective");
      const double share = HardShare(r);
      EXPECT_GT(share, 0.05) << composite;
      EXPECT_LT(share, 0.5) << composite;
      // Exactly the blocks' pixels are hard.
      Scene s = LoadScene(CornellBox(), LoadOptions{});
      for (size_t p = 0; p < r.mask.alpha.size(); ++p) {
        const int obj = r.gbuffer[p].object;
        const bool box = obj >= 0 && s.objects[obj].name.find("block") != std::string::npos;
        ASSERT_EQ(r.mask.alpha[p] >= 1.0f, box) << composite << " pixel " << p;
      }
      EXPECT_GT(r.stats.mmlt.chains, 0);
    }
    // Block noise measured 0.0091, 0.022, 0.011 (direct, indirect, all; blend and binary
    // alike), MMLT's part 0.045 (blend) and 0.032 (binary); caps 1.5x the larger (stuck
    // chains: MMLT's part 0.16 and 0.091, everything else passing).
    const double noise[3] = {0.014, 0.033, 0.017};
    for (Layer l : {Layer::kDirect, Layer::kIndirect, Layer::kAll})
      ExpectAgree(sel, composite, ibpt, "ibpt", l, std::string("cornell-box blocks to mmlt ") + LayerName(l),
                  noise[int(l)], nullptr, false);
    ExpectMcmcNoiseBelow(sel, 0.067, std::string("cornell-box blocks to mmlt ") + composite);

    // No seam: the mean indirect light over 4-neighbour pairs that straddle the mask's
    // border (where the two methods meet), against IBPT's over the same pairs, by the
    // runs' spread.
    const std::vector<float>& alpha = sel.r[0].mask.alpha;
    auto border_mean = [&](const RenderResult& r) {
      const Image& img = r.indirect;
      double sum = 0;
      long n = 0;
      for (int y = 0; y < kSize; ++y)
        for (int x = 0; x + 1 < kSize; ++x) {
          size_t p = size_t(y) * kSize + x;
          if ((alpha[p] >= 1.0f) == (alpha[p + 1] >= 1.0f)) continue;
          for (int c = 0; c < 3; ++c) sum += 0.5 * (img.at(x, y, c) + img.at(x + 1, y, c));
          ++n;
        }
      return n > 0 ? sum / double(n) : 0.0;
    };
    auto [ms, vs] = MeanOverRuns(sel, border_mean);
    auto [mi, vi] = MeanOverRuns(ibpt, border_mean);
    const double z = (ms - mi) / std::sqrt(vs + vi + 1e-30);
    std::printf("%s: border pairs mean %.5f vs ibpt %.5f (z %.2f)\n", composite, ms, mi, z);
    EXPECT_GT(ms, 0.0);
    EXPECT_LT(std::fabs(z), 4.0) << composite;
  }
}

// The mask from the noise itself on caustics. Each run's image is compared as it is (not
// scaled to the reference's mean as MMLT's are: b scales only the hard pixels' part).
// Where the chains' light is heavy-tailed (the glass sphere's inside) the share of chains
// in each region comes from the bootstrap and moves between regions only by accepted
// large steps; with b refined by the large steps the easy regions' MMLT part came out
// 1.5x too bright here, which fails this test (median z^2 2.9), hence MmltConfig::refine_b.
// The image's scale in the hard region is then the bootstrap's, whose heavy tail (rare
// bright paths through the glass) makes it low in most runs unless the bootstrap is
// large: with 100,000 paths the indirect mean came out 7.7 % low (z -5.9); so 10^6. (glass and mirror spheres, small lamp): the
// composite converges to IBPT's image at 64 segments, and the mask finds hard pixels.
TEST(SelectiveAgrees, CornellBoxSphereOwnMask) {
  // The default --hard-variance leaves this scene to IBPT in most runs (its spheres and
  // floor measure 8-30); 6 sends them to MMLT, which is what this test is about.
  Runs sel = RenderSelective(CornellBoxSphere(), Selective(64, 512, [](RenderSettings& st) {
                               st.bootstrap = 1000000;
                               st.mask.hard_variance = 6;
                             }), 31, 63);
  for (const RenderResult& r : sel.r) {
    std::printf("CornellBox-Sphere mask: %.1f%% hard, decision %s\n", 100 * HardShare(r),
                r.stats.selective.decision.c_str());
    EXPECT_GT(HardShare(r), 0.0);
  }
  Runs ibpt = RenderIbpt(CornellBoxSphere(), 128, 63);
  // Block noise measured 0.0071, 0.016, 0.0094 (direct, indirect, all), MMLT's part 0.20
  // (the mask holds the floor too: 5-24 % of the pixels; 0.054 when it held the spheres
  // only); caps 1.5x that.
  const double noise[3] = {0.011, 0.024, 0.014};
  for (Layer l : {Layer::kDirect, Layer::kIndirect, Layer::kAll})
    ExpectAgree(sel, "selective", ibpt, "ibpt", l, std::string("CornellBox-Sphere selective ") + LayerName(l),
                noise[int(l)], nullptr, false);
  ExpectMcmcNoiseBelow(sel, 0.30, "CornellBox-Sphere selective");
}

// The same mask with a bootstrap of 100,000 paths: MMLT's own b, heavy-tailed through the
// glass, then leaves the hard pixels' indirect light low (measured: 0.68 of IBPT's there
// over the six runs, z -16), and --mmlt-normalisation omc, which takes the hard class's
// total from the OMC passes, brings it back (1.009, z 1.1). Each run's hard
// pixels (its own mask) are summed in it and in IBPT's mean image.
TEST(SelectiveAgrees, OmcNormalisationGivesTheHardPixelsIbptsLight) {
  Runs sel = RenderSelective(CornellBoxSphere(), Selective(64, 512, [](RenderSettings& st) {
                               st.bootstrap = 100000;
                               st.mask.hard_variance = 6;
                               st.mmlt_normalisation = MmltNormalisation::kOmc;
                             }), 31, 63);
  Runs ibpt = RenderIbpt(CornellBoxSphere(), 128, 63);
  const double k = double(ibpt.r.size());
  std::vector<double> ratio;
  double var_ibpt = 0;  // of the mean ratio, from IBPT's spread over its runs
  for (const RenderResult& r : sel.r) {
    ASSERT_EQ(r.stats.selective.decision, "selective");
    auto hard_sum = [&](const Image& im) {
      double t = 0;
      for (size_t p = 0; p < r.mask.alpha.size(); ++p)
        if (r.mask.alpha[p] >= 1.0f) t += PixelLuminance(im, p);
      return t;
    };
    std::vector<double> per_run;
    for (const RenderResult& q : ibpt.r) per_run.push_back(hard_sum(q.indirect));
    double m = 0, v = 0;
    for (double x : per_run) m += x / k;
    for (double x : per_run) v += (x - m) * (x - m) / (k - 1) / k;
    ASSERT_GT(m, 0.0);
    ratio.push_back(hard_sum(r.indirect) / m);
    var_ibpt += v / (m * m) / double(sel.r.size() * sel.r.size());
  }
  const double n = double(ratio.size());
  double mean = 0, var = 0;
  for (double x : ratio) mean += x / n;
  for (double x : ratio) var += (x - mean) * (x - mean) / (n - 1) / n;
  const double z = (mean - 1.0) / std::sqrt(var + var_ibpt);
  std::printf("hard pixels' indirect light against IBPT's: %.4f (z %.2f)\n", mean, z);
  EXPECT_LT(std::fabs(z), 3.0);
}

// Light tracing as the OMC method cannot render pixels that see a mirror or smooth glass
// first: the mask gives them alpha = 1 and MMLT renders all their light, direct too. The
// spheres (and the whole image) converge to IBPT's.
TEST(SelectiveAgrees, LightTracingLeavesDeltaPixelsToMmlt) {
  Runs sel =
      RenderSelective(CornellBoxSphere(), Selective(64, 512, [](RenderSettings& st) { st.omc = OmcMethod::kLt; }), 51, 63);
  for (const RenderResult& r : sel.r) {
    size_t delta = 0;
    for (size_t p = 0; p < r.gbuffer.size(); ++p)
      if (r.gbuffer[p].flags & SL_GB_DELTA_CAMERA_VERTEX) {
        ++delta;
        ASSERT_EQ(r.mask.alpha[p], 1.0f) << "pixel " << p;
      }
    EXPECT_GT(delta, 100u);
    // MMLT renders direct light there (and only there).
    EXPECT_GT(r.stats.mmlt.chains_per_length[2], 0);
  }
  Runs ibpt = RenderIbpt(CornellBoxSphere(), 128, 63);
  // Block noise measured 0.014, MMLT's part 0.059; caps 1.5x that.
  ExpectAgree(sel, "selective lt", ibpt, "ibpt", Layer::kAll, "CornellBox-Sphere selective with lt", 0.021, nullptr,
              false);
  ExpectMcmcNoiseBelow(sel, 0.088, "CornellBox-Sphere selective with lt");
  // The spheres alone: their pixels' mean against IBPT's.
  auto sphere_mean = [](const RenderResult& r) {
    Image img = r.Combined();
    double sum = 0;
    long n = 0;
    for (size_t p = 0; p < r.gbuffer.size(); ++p)
      if (r.gbuffer[p].flags & SL_GB_DELTA_CAMERA_VERTEX) {
        for (int c = 0; c < 3; ++c) sum += img.data[p * 3 + c];
        ++n;
      }
    return sum / double(std::max(1L, n));
  };
  auto [ms, vs] = MeanOverRuns(sel, sphere_mean);
  // IBPT's own G-buffer is the same camera, so the same pixels.
  auto [mi, vi] = MeanOverRuns(ibpt, sphere_mean);
  const double z = (ms - mi) / std::sqrt(vs + vi + 1e-30);
  std::printf("spheres (delta pixels): selective lt %.5f vs ibpt %.5f (z %.2f)\n", ms, mi, z);
  EXPECT_GT(ms, 0.5 * mi);
  EXPECT_LT(std::fabs(z), 4.0);
}

// --mmlt-gate measured under a time budget, both ends (SELMLT_DEBUG_TRIAL forces the
// decision; the arithmetic that makes it is tests/unit/test_mmlt_trial.cpp): dropped,
// MMLT leaves nothing in the image, the OMC method renders the blocks' indirect light too
// (unweighted by alpha) and its image takes back the mask's samples; kept, MMLT renders
// the blocks. The blocks' indirect mean against IBPT's: the noise of that mean is a few
// percent at the mask's 8 samples, and the fault this catches (the weight 1 - alpha = 0
// left on the blocks) is all of it. Under sample budgets the trial decides at fixed shares
// of the work, so every run has decided by the end.
TEST(SelectiveTrial, DroppedOrKeptTheImageIsWhole) {
  Runs ibpt = RenderIbpt(CornellBox(), 64);
  Scene scene = LoadScene(CornellBox(), LoadOptions{});
  const std::vector<float>* alpha = nullptr;
  auto blocks_indirect = [&](const RenderResult& r) {
    double sum = 0;
    long n = 0;
    for (size_t p = 0; p < alpha->size(); ++p)
      if ((*alpha)[p] >= 1.0f) {
        for (int c = 0; c < 3; ++c) sum += r.indirect.data[p * 3 + c];
        ++n;
      }
    return sum / double(std::max(1L, n));
  };
  for (const char* force : {"drop", "keep"}) {
    ::setenv("SELMLT_DEBUG_TRIAL", force, 1);
    const bool drop = std::string(force) == "drop";
    Runs runs = RenderRuns(CornellBox(), kSize, "selective", Selective(32, 32, [&](RenderSettings& st) {
                             BlocksToMcmc("blend")(st);
                             st.mmlt_gate = RenderSettings::MmltGate::kMeasured;
                           }), drop ? 131 : 137, 1, nullptr, kMaxDepth);
    ::unsetenv("SELMLT_DEBUG_TRIAL");
    const RenderResult& r = runs.r[0];
    alpha = &r.mask.alpha;
    std::printf("%s: decision %s, trial %s, %ld OMC spp (film %ld), predicted relMSE %.3g with MMLT, %.3g without\n",
                force, r.stats.selective.decision.c_str(), r.stats.selective.mmlt_trial.c_str(),
                r.stats.selective.omc_spp, r.stats.spp, r.stats.selective.trial_with_mmlt / double(kSize * kSize),
                r.stats.selective.trial_without_mmlt / double(kSize * kSize));
    ASSERT_EQ(r.stats.selective.mmlt_trial, drop ? "dropped" : "kept");
    EXPECT_GT(r.stats.selective.trial_with_mmlt, 0.0);
    EXPECT_GT(r.stats.selective.trial_without_mmlt, 0.0);
    double mcmc = 0;
    for (float v : r.indirect_mcmc.data) mcmc += v;
    for (const Image* im : {&r.direct, &r.indirect, &r.indirect_omc, &r.indirect_mcmc})
      for (float v : im->data) ASSERT_TRUE(std::isfinite(v) && v >= 0.0f) << force << ": " << v;
    const double m = blocks_indirect(r), ref = MeanOverRuns(ibpt, blocks_indirect).first;
    std::printf("%s: blocks' indirect mean %.5f, ibpt %.5f\n", force, m, ref);
    EXPECT_NEAR(m / ref, 1.0, 0.15) << force;
    if (drop) {
      EXPECT_EQ(r.stats.selective.decision, "omc");
      EXPECT_EQ(mcmc, 0.0);
      EXPECT_EQ(r.stats.selective.omc_spp, r.stats.spp + 8);  // the mask's 8 are back
    } else {
      EXPECT_EQ(r.stats.selective.decision, "selective");
      EXPECT_GT(mcmc, 0.0);
      EXPECT_EQ(r.stats.selective.omc_spp, r.stats.spp);
    }
  }
}

// alpha = eps everywhere (every material to OMC): no MMLT is built or run and the image
// is IBPT's; above the share of hard pixels for MMLT everywhere, alpha = 1 everywhere and
// the composite is IBPT's direct light plus MMLT's indirect light, which converge too.
TEST(SelectiveDecides, NoHardPixelMeansNoMmltAndManyMeanMmltEverywhere) {
  Runs ibpt = RenderIbpt(CornellBox(), 64);
  Runs omc_only = RenderSelective(CornellBox(), Selective(32, 64, [](RenderSettings& st) {
                                    Scene s = LoadScene(CornellBox(), LoadOptions{});
                                    for (const std::string& m : s.material_names) st.overrides.push_back({m, false});
                                  }), 81);
  for (const RenderResult& r : omc_only.r) {
    EXPECT_EQ(r.stats.selective.decision, "omc");
    EXPECT_EQ(r.stats.mmlt.chains, 0);
    EXPECT_EQ(HardShare(r), 0.0);
    double mcmc = 0;
    for (float v : r.indirect_mcmc.data) mcmc += v;
    EXPECT_EQ(mcmc, 0.0);
  }
  // Block noise measured 0.011 (IBPT's alone); cap 1.5x that.
  ExpectAgree(omc_only, "selective (eps everywhere)", ibpt, "ibpt", Layer::kAll, "cornell-box eps everywhere", 0.017,
              nullptr, false);

  Runs everywhere = RenderSelective(CornellBox(), Selective(32, 256, [](RenderSettings& st) {
                                      Scene s = LoadScene(CornellBox(), LoadOptions{});
                                      st.overrides.push_back({s.objects[0].name, true});  // at least one hard pixel
                                      st.mmlt_everywhere_share = 1e-6;
                                    }), 91);
  for (const RenderResult& r : everywhere.r) {
    EXPECT_EQ(r.stats.selective.decision, "mmlt everywhere");
    EXPECT_EQ(HardShare(r), 1.0);
    double omc = 0;
    for (float v : r.indirect_omc.data) omc += v;
    EXPECT_EQ(omc, 0.0);
  }
  // Block noise measured 0.0089 (direct, IBPT's) and 0.034 (indirect, MMLT's); caps 1.5x that.
  const double noise[2] = {0.014, 0.052};
  for (Layer l : {Layer::kDirect, Layer::kIndirect})
    ExpectAgree(everywhere, "selective (alpha 1)", ibpt, "ibpt", l, std::string("cornell-box alpha 1 ") + LayerName(l),
                noise[int(l)]);
}

// The variance mask (issue 19) at 16 samples per pixel: ordinary Monte Carlo noise is not
// hard light. The diffuse Cornell box has no hard pixel and runs no MMLT in any run; in
// CornellBox-Sphere the glass and mirror spheres and the caustic's floor measure well
// above the walls (the middle of the three, against the largest wall, by medians over runs).
TEST(SelectiveDecides, TheVarianceMaskFlagsHardLightNotNoise) {
  auto mask_only = [](RenderSettings& st) {
    st.spp = 16;
    st.mask_spp = 16;
    st.mutations_per_pixel = 1;
    st.bootstrap = 4096;
  };
  // The largest region value of each object over its pixels, per run.
  auto by_object = [](const std::string& path, const Runs& runs) {
    Scene s = LoadScene(path, LoadOptions{});
    std::map<std::string, std::vector<double>> values;
    for (const RenderResult& r : runs.r) {
      std::map<std::string, double> run;
      for (size_t p = 0; p < r.gbuffer.size(); ++p)
        if (r.gbuffer[p].object >= 0) {
          double& v = run[s.objects[size_t(r.gbuffer[p].object)].name];
          v = std::max(v, double(r.mask.aggregated[p]));
        }
      for (const auto& [name, v] : run) values[name].push_back(v);
    }
    return values;
  };
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  };

  const Runs cornell = RenderRuns(CornellBox(), kSize, "selective", mask_only, 101, kSelectiveRuns, nullptr, kMaxDepth);
  for (const RenderResult& r : cornell.r) {
    EXPECT_EQ(r.stats.selective.decision, "omc");
    EXPECT_EQ(r.stats.mmlt.chains, 0);
    EXPECT_LT(HardShare(r), 0.02);
  }
  // Measured at 128x128: 0.37-2.6 (relative variance per sample of IBPT's indirect light).
  for (const auto& [name, v] : by_object(CornellBox(), cornell)) {
    std::printf("cornell-box %s: largest region value %.3g\n", name.c_str(), *std::max_element(v.begin(), v.end()));
    for (double x : v) EXPECT_LT(x, 8.0) << name;
  }

  const Runs spheres = RenderRuns(CornellBoxSphere(), kSize, "selective", mask_only, 111, kSelectiveRuns, nullptr, 63);
  const auto values = by_object(CornellBoxSphere(), spheres);
  double walls = 0;
  std::vector<double> hard;
  for (const auto& [name, v] : values) {
    const double m = median(v);
    std::printf("CornellBox-Sphere %s: median region value %.3g\n", name.c_str(), m);
    if (name.find("Sphere") != std::string::npos || name == "floor") hard.push_back(m);
    if (name.find("Wall") != std::string::npos || name == "ceiling") walls = std::max(walls, m);
  }
  // Measured at 64x64 (medians over six runs, two sets of seeds): walls and ceiling
  // 0.65-1.3 (a single run that caught one firefly: 90-100, hence medians); the spheres
  // 7.6-29 and the floor under the glass sphere's caustic 8-14, the middle of the three
  // 12-14.
  ASSERT_EQ(hard.size(), 3u);
  EXPECT_LT(walls, 4.0);
  EXPECT_GT(median(hard), 4.0 * walls);
}
