// KHR_materials_dispersion's two tables of numbers, on the host: the index of refraction
// per wavelength (include/selmlt/device_types.h) against the Abbe number it is defined by,
// and the wavelength bins with their colour weights (kernels/sampling/spectrum.h, from
// scripts/make_spectrum.py) against what integrators/dispersion.h needs of them. The
// renders that use them: tests/convergence (a furnace, a slab against Snell's law, methods
// agreeing on rainbow caustics) and tests/unit/test_wavefront.cpp.
#include <gtest/gtest.h>

#include <selmlt/device_types.h>

#include <cmath>

#include "../../kernels/sampling/spectrum.h"

namespace {

// Abbe's V_d = (n_d - 1) / (n_F - n_C) at the Fraunhofer lines d, F and C, and n_d itself
// at 587.6 nm: the two facts the extension defines its Cauchy fit by.
TEST(Dispersion, IorFollowsTheAbbeNumber) {
  for (float ior : {1.33f, 1.5f, 2.4f})
    for (float dispersion : {0.1f, 0.36f, 1.0f, 2.04f}) {
      const double nd = sl_dispersion_ior(ior, dispersion, 587.56f), nf = sl_dispersion_ior(ior, dispersion, 486.13f),
                   nc = sl_dispersion_ior(ior, dispersion, 656.27f);
      EXPECT_NEAR(nd, ior, 2e-4 * ior) << ior << " " << dispersion;
      EXPECT_NEAR((nd - 1) / (nf - nc), 20.0 / dispersion, 0.01 * 20.0 / dispersion) << ior << " " << dispersion;
      EXPECT_GT(sl_dispersion_ior(ior, dispersion, 400), sl_dispersion_ior(ior, dispersion, 700));  // blue bends more
    }
  EXPECT_EQ(sl_dispersion_ior(1.5f, 0, 400), 1.5f);
  EXPECT_GE(sl_dispersion_ior(1.01f, 20, 700), 1.0f);  // never below vacuum
}

// The sampled weight's expectation is white, so a furnace stays white; every bin's weight
// sums to 3 over its channels, so a path keeps its energy; the CDF rises to 1; and the
// colours are the spectrum's in order (violet is blue with some red, 530 nm green, 620 nm red).
TEST(Dispersion, SpectrumBinsAverageToWhiteAndKeepEnergy) {
  double mean[3] = {0, 0, 0};
  for (int b = 0; b < SL_SPECTRUM_BINS; ++b) {
    const double p = sl_spectrum_cdf[b + 1] - sl_spectrum_cdf[b];
    EXPECT_GT(p, 0) << b;
    const float* w = &sl_spectrum_weight[3 * b];
    EXPECT_NEAR(w[0] + w[1] + w[2], 3.0, 1e-5) << b;
    for (int c = 0; c < 3; ++c) {
      EXPECT_GE(w[c], 0) << b;
      mean[c] += p * w[c];
    }
  }
  EXPECT_EQ(sl_spectrum_cdf[0], 0.0f);
  EXPECT_EQ(sl_spectrum_cdf[SL_SPECTRUM_BINS], 1.0f);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(mean[c], 1.0, 2e-5) << c;
  auto weight_at = [](float nm) {
    const int b = int((nm - SL_SPECTRUM_MIN_NM) / (SL_SPECTRUM_MAX_NM - SL_SPECTRUM_MIN_NM) * SL_SPECTRUM_BINS);
    return &sl_spectrum_weight[3 * b];
  };
  EXPECT_GT(weight_at(450)[2], 2.5f);
  EXPECT_GT(weight_at(530)[1], 2.5f);
  EXPECT_GT(weight_at(620)[0], 2.5f);
  EXPECT_GT(weight_at(400)[0], 0.1f);  // violet
}

// sl_spectrum_sample inverts the CDF: u in a bin's interval gives that bin and a
// wavelength inside it, in order, so uniform u draw the bins with their probabilities.
TEST(Dispersion, SpectrumSamplingInvertsTheCdf) {
  const float bin_nm = (SL_SPECTRUM_MAX_NM - SL_SPECTRUM_MIN_NM) / SL_SPECTRUM_BINS;
  float last = 0;
  for (int i = 0; i < 100000; ++i) {
    const float u = (i + 0.5f) / 100000;
    float nm;
    const int b = sl_spectrum_sample(u, &nm);
    ASSERT_GE(b, 0);
    ASSERT_LT(b, SL_SPECTRUM_BINS);
    EXPECT_GE(u, sl_spectrum_cdf[b]) << u;
    EXPECT_LT(u, sl_spectrum_cdf[b + 1]) << u;
    EXPECT_GE(nm, SL_SPECTRUM_MIN_NM + b * bin_nm - 1e-3f);
    EXPECT_LE(nm, SL_SPECTRUM_MIN_NM + (b + 1) * bin_nm + 1e-3f);
    EXPECT_GE(nm, last - 1e-3f) << u;  // monotone
    last = nm;
  }
}

}  // namespace
