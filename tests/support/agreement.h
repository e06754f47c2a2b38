// Agreement of two estimators of the same image, for the convergence tests: each renders
// several times with different seeds; block means (4x4) are compared by the variance
// measured over the runs, and the image's mean apart (see test_mmlt_convergence.cpp for
// why: correlated, heavy-tailed errors, and a normalisation that moves every block).
#pragma once

#include <gtest/gtest.h>

#include <selmlt/image.h>
#include <selmlt/render.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "checked_render.h"

namespace selmlt::test {

constexpr int kBlock = 4;

enum class Layer { kDirect, kIndirect, kAll };
inline const char* LayerName(Layer l) { return l == Layer::kDirect ? "direct" : l == Layer::kIndirect ? "indirect" : "all"; }

using SettingsEdit = std::function<void(RenderSettings&)>;

struct Runs {
  std::vector<RenderResult> r;
  Image Layered(size_t i, Layer l) const {
    return l == Layer::kDirect ? r[i].direct : l == Layer::kIndirect ? r[i].indirect : r[i].Combined();
  }
};

// Samples per pixel (MMLT: mutations per chain) in every pass of the renders here: MMLT's
// normalisation and the selective method's interleaving follow the passes, so with a fixed
// size a seed's image is the same on every run and machine, and every statistic below has
// the value it was measured with.
constexpr long kPassSize = 32;

// `count` renders of `path` at size x size by `method`, seeds seed + 7919 i (shared with
// the other tests of the run that ask for the same, checked_render.h; `edit` needs
// `edit_key` for that).
inline Runs RenderRuns(const std::string& path, int size, const std::string& method, const SettingsEdit& settings,
                       uint32_t seed, int count, const SceneEdit& edit, int max_depth,
                       const std::string& edit_key = "") {
  Runs runs;
  for (int i = 0; i < count; ++i) {
    RenderSettings st;
    st.method = ParseMethod(method);
    st.max_depth = max_depth;
    st.seed = seed + 7919u * uint32_t(i);
    st.progress = false;
    st.pass_size = kPassSize;
    settings(st);
    runs.r.push_back(CheckedRender(path, size, st, edit, edit_key));
  }
  return runs;
}

// The IBPT references of the MMLT and selective tests: one seed and count for all, so
// that tests that need the same reference (scene, size, samples, depth) share its renders.
constexpr uint32_t kReferenceSeed = 601;
constexpr int kReferenceRuns = 4;
inline Runs IbptReference(const std::string& path, int size, long spp, int max_depth, const SceneEdit& edit = nullptr,
                          const std::string& edit_key = "") {
  return RenderRuns(path, size, "ibpt", [=](RenderSettings& st) { st.spp = spp; }, kReferenceSeed, kReferenceRuns,
                    edit, max_depth, edit_key);
}

// Block means over the runs and the variance of that mean, per block and channel.
struct Blocks {
  std::vector<double> mean, var;
  double image_mean = 0, image_var = 0;  // of the whole image's mean luminance
};

// With `mean_to` > 0 every run is first scaled so that its mean luminance is `mean_to`.
inline Blocks BlockStats(const Runs& runs, Layer layer, std::function<double(int, int)> scale = nullptr,
                         double mean_to = 0) {
  const int kSize = runs.r.at(0).direct.width;
  const int nb = kSize / kBlock;
  Blocks b;
  b.mean.assign(nb * nb * 3, 0.0);
  b.var.assign(nb * nb * 3, 0.0);
  std::vector<std::vector<double>> values(runs.r.size());
  std::vector<double> lum(runs.r.size(), 0.0);
  for (size_t i = 0; i < runs.r.size(); ++i) {
    Image img = runs.Layered(i, layer);
    values[i].assign(nb * nb * 3, 0.0);
    for (int y = 0; y < kSize; ++y)
      for (int x = 0; x < kSize; ++x) {
        double s = scale ? scale(x, y) : 1.0;
        for (int c = 0; c < 3; ++c) values[i][((y / kBlock) * nb + x / kBlock) * 3 + c] += s * img.at(x, y, c);
        lum[i] += s * (0.2126 * img.at(x, y, 0) + 0.7152 * img.at(x, y, 1) + 0.0722 * img.at(x, y, 2));
      }
    for (double& v : values[i]) v /= kBlock * kBlock;
    lum[i] /= kSize * kSize;
    if (mean_to > 0 && lum[i] > 0) {
      for (double& v : values[i]) v *= mean_to / lum[i];
      lum[i] = mean_to;
    }
  }
  const double k = double(runs.r.size());
  for (size_t j = 0; j < b.mean.size(); ++j) {
    double m = 0, m2 = 0;
    for (auto& v : values) m += v[j];
    m /= k;
    for (auto& v : values) m2 += (v[j] - m) * (v[j] - m);
    b.mean[j] = m;
    b.var[j] = m2 / (k - 1) / k;
  }
  for (double l : lum) b.image_mean += l / k;
  for (double l : lum) b.image_var += (l - b.image_mean) * (l - b.image_mean) / (k - 1) / k;
  return b;
}

// The noise of `a` block by block: the median over blocks of the standard error of a
// block mean over the runs, relative to that mean.
inline double MedianRelativeNoise(const Blocks& a) {
  std::vector<double> rel;
  for (size_t j = 0; j < a.mean.size(); ++j)
    if (a.mean[j] > 0) rel.push_back(std::sqrt(a.var[j]) / a.mean[j]);
  if (rel.empty()) return 0;
  std::nth_element(rel.begin(), rel.begin() + rel.size() / 2, rel.end());
  return rel[rel.size() / 2];
}

// The selective method's MMLT part alone (indirect_mcmc), over the blocks it lights: its
// pixels are a few of the image's, so the whole image's noise would not see it.
inline double McmcNoise(const Runs& runs) {
  Runs mcmc;
  for (const RenderResult& r : runs.r) {
    RenderResult m;
    m.direct = Image(r.indirect_mcmc.width, r.indirect_mcmc.height, 3);
    m.indirect = r.indirect_mcmc;
    mcmc.r.push_back(std::move(m));
  }
  return MedianRelativeNoise(BlockStats(mcmc, Layer::kIndirect));
}
inline void ExpectMcmcNoiseBelow(const Runs& runs, double max_noise, const std::string& what) {
  const double noise = McmcNoise(runs);
  std::printf("%s: MMLT part's block noise %.4f (cap %.4f)\n", what.c_str(), noise, max_noise);
  EXPECT_LT(noise, max_noise) << what << ": MMLT's part is noisier than measured (stuck chains?)";
}

// `a` (MMLT) and `b` (the reference) estimate the same image: its shape block by block,
// and its mean.
// Each run of `a` is scaled to `b`'s mean first (MMLT: the normalisation's error moves
// every block of a run together) unless `scale_runs` is false (the selective method,
// where it scales only MMLT's part of the image).
// The z's measure agreement only as well as the runs measure their noise: chains that
// stick (a run's light piled on a few paths) make every block's spread over the runs so
// large that anything agrees. So `a`'s noise, MedianRelativeNoise, must stay below
// `max_noise`, which each caller sets to 1.5x the value measured at its seeds: over three
// seed sets it moved by 10 % at most (cornell-box 0.042-0.046 direct, 0.071-0.072
// indirect; CornellBox-Sphere indirect 0.039-0.042), while stuck chains (planted: no
// large steps, small steps of 1e-5) raised it 3-5x and, in three of four tests, passed
// every other check.
inline void ExpectAgree(const Runs& ra, const char* na, const Runs& rb, const char* nb, Layer layer, const std::string& what,
                        double max_noise, std::function<double(int, int)> b_scale = nullptr, bool scale_runs = true) {
  const Blocks b = BlockStats(rb, layer, b_scale);
  const Blocks raw = BlockStats(ra, layer);
  const Blocks a = scale_runs ? BlockStats(ra, layer, nullptr, b.image_mean) : raw;
  std::vector<double> z2;
  for (size_t j = 0; j < a.mean.size(); ++j) {
    if (a.mean[j] == 0 && b.mean[j] == 0) continue;
    z2.push_back((a.mean[j] - b.mean[j]) * (a.mean[j] - b.mean[j]) / (a.var[j] + b.var[j] + 1e-20));
  }
  ASSERT_GT(z2.size(), 300u) << what;
  std::sort(z2.begin(), z2.end());
  double median = z2[z2.size() / 2];
  double tail = double(z2.end() - std::upper_bound(z2.begin(), z2.end(), 16.0)) / double(z2.size());
  double gz = (raw.image_mean - b.image_mean) / std::sqrt(raw.image_var + b.image_var + 1e-30);
  const double noise = MedianRelativeNoise(a), noise_b = MedianRelativeNoise(b);
  std::printf("%s: %s vs %s: %zu block values, median z^2 %.3f, |z| > 4: %.4f, image mean %.5f vs %.5f (z %.2f), "
              "block noise %.4f (cap %.4f) vs %.4f\n",
              what.c_str(), na, nb, z2.size(), median, tail, raw.image_mean, b.image_mean, gz, noise, max_noise, noise_b);
  // For t with 5 degrees of freedom the median of z^2 is 0.53, and over 600-800 values
  // it stays within 0.45-0.62; 0.8 is outside that. Stuck chains make the tail heavier
  // than t's 1 % (3 % measured on CornellBox-Sphere), hence 6 %.
  EXPECT_LT(median, 0.8) << what << ": " << na << " vs " << nb;
  EXPECT_LT(tail, 0.06) << what << ": " << na << " vs " << nb;
  EXPECT_LT(std::fabs(gz), 4.5) << what << ": " << na << " vs " << nb;
  EXPECT_LT(noise, max_noise) << what << ": " << na << " is noisier than measured (stuck chains?)";
}

}  // namespace selmlt::test
