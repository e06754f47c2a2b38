// The Sobol sample source's points (include/selmlt/sobol.h, kernels/sampling/source_sobol.h),
// computed by the shared header on the host; that the kernels draw the same numbers is
// SampleSourceReplay.*/Sobol. A pixel's samples of every 2D decision are a (0,m,2)-net at
// each power of two (in any aligned block of sample indices, so later passes too), its 1D
// decisions are stratified, and decisions, pixels and seeds are uncorrelated.
#include <gtest/gtest.h>

#include <selmlt/sobol.h>

#include <cmath>
#include <utility>
#include <vector>

#include "../../kernels/sampling/dims.h"

namespace {

float Number(uint32_t seed, uint32_t path, uint32_t sample, int stream, int dim) {
  const int first = sl_decision_dim(stream, dim);
  if (sl_decision_vertex(stream, first) >= SL_SOBOL_VERTICES) return sl_hash_uniform(sl_path_key(seed, path, sample), stream, dim);
  return sl_sobol_uniform(sl_path_key(seed, path, 0xffffffffu), sample, stream, first, dim - first);
}

struct Decision {
  int stream, dim;
};

// The 2D decisions of each stream's vertices that draw Sobol points (sampling/dims.h).
std::vector<Decision> TwoDimensional() {
  std::vector<Decision> d = {{SL_STREAM_CAMERA, SL_DIM_PIXEL},
                             {SL_STREAM_LIGHT, SL_DIM_LIGHT_POS},
                             {SL_STREAM_LIGHT, SL_DIM_LIGHT_DIR}};
  for (int v = 0; v < SL_SOBOL_VERTICES; ++v) {
    d.push_back({SL_STREAM_CAMERA, camera_dim(v, SL_DIM_DIRECTION)});
    d.push_back({SL_STREAM_LIGHT, light_dim(v, SL_DIM_DIRECTION)});
    d.push_back({SL_STREAM_CONNECT, connect_dim(v, SL_DIM_NEE_POS)});
  }
  return d;
}

std::vector<Decision> OneDimensional() {
  std::vector<Decision> d = {{SL_STREAM_LIGHT, SL_DIM_LIGHT_SELECT}, {SL_STREAM_CONNECT, connect_dim(0, SL_DIM_STRATEGY)}};
  for (int v = 0; v < SL_SOBOL_VERTICES; ++v) {
    d.push_back({SL_STREAM_CAMERA, camera_dim(v, SL_DIM_LOBE)});
    d.push_back({SL_STREAM_CAMERA, camera_dim(v, SL_DIM_RR)});
    d.push_back({SL_STREAM_LIGHT, light_dim(v, SL_DIM_LOBE)});
    d.push_back({SL_STREAM_CONNECT, connect_dim(v, SL_DIM_NEE_SELECT)});
  }
  return d;
}

double Pearson(const std::vector<double>& a, const std::vector<double>& b) {
  double ma = 0, mb = 0;
  for (size_t i = 0; i < a.size(); ++i) ma += a[i], mb += b[i];
  ma /= a.size();
  mb /= b.size();
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

}  // namespace

TEST(SobolPoints, TheSecondDimensionIsSobols) {
  // By its definition: direction numbers v_1 = 2^31, v_k = v_{k-1} ^ v_{k-1} >> 1, xored
  // over the index's set bits (the header computes it by sums over bit supersets).
  for (uint32_t i = 0; i < 70000; i = i < 4096 ? i + 1 : i * 3 + 7) {
    uint32_t v = 0x80000000u, want = 0;
    for (uint32_t j = i; j != 0; j >>= 1, v ^= v >> 1)
      if (j & 1u) want ^= v;
    ASSERT_EQ(sl_reverse_bits(sl_sobol_1_reversed(i)), want) << "index " << i;
  }
  // The sequence's start in index order (not Gray-code order): 0, 1/2, 3/4, 1/4, 5/8, 1/8, 3/8, 7/8.
  const double start[8] = {0, 0.5, 0.75, 0.25, 0.625, 0.125, 0.375, 0.875};
  for (uint32_t i = 0; i < 8; ++i) EXPECT_EQ(sl_reverse_bits(sl_sobol_1_reversed(i)) / 4294967296.0, start[i]);
}

TEST(SobolPoints, PairsFollowTheDimensionLayout) {
  // The second coordinate of each 2D decision belongs to it; 1D decisions to themselves.
  for (const Decision& d : TwoDimensional()) {
    EXPECT_EQ(sl_decision_dim(d.stream, d.dim), d.dim);
    EXPECT_EQ(sl_decision_dim(d.stream, d.dim + 1), d.dim) << "stream " << d.stream << " dim " << d.dim;
  }
  for (const Decision& d : OneDimensional()) EXPECT_EQ(sl_decision_dim(d.stream, d.dim), d.dim);
}

TEST(SobolPoints, EveryTwoDimensionalDecisionIsANetAtEachPowerOfTwo) {
  for (uint32_t seed : {0u, 5u})
    for (uint32_t path : {0u, 1u, 4097u})
      for (const Decision& d : TwoDimensional())
        for (int m = 1; m <= 8; ++m)
          for (uint32_t block : {0u, 1u, 3u}) {
            const uint32_t n = 1u << m;
            std::vector<std::pair<float, float>> pts;
            for (uint32_t i = block * n; i < (block + 1) * n; ++i)
              pts.push_back({Number(seed, path, i, d.stream, d.dim), Number(seed, path, i, d.stream, d.dim + 1)});
            // Every elementary interval of area 1/n (2^a x 2^(m-a) cells) holds exactly one point.
            for (int a = 0; a <= m; ++a) {
              const int nx = 1 << a, ny = 1 << (m - a);
              std::vector<int> count(n, 0);
              for (auto [x, y] : pts) {
                ASSERT_TRUE(x >= 0.0f && x < 1.0f && y >= 0.0f && y < 1.0f);
                ++count[size_t(int(y * ny)) * nx + int(x * nx)];
              }
              for (uint32_t c = 0; c < n; ++c)
                ASSERT_EQ(count[c], 1) << "seed " << seed << " path " << path << " stream " << d.stream << " dim "
                                       << d.dim << ": samples " << block * n << ".." << (block + 1) * n - 1
                                       << ", cells " << nx << "x" << ny;
            }
          }
}

TEST(SobolPoints, OneDimensionalDecisionsAreStratified) {
  for (uint32_t path : {0u, 77u})
    for (const Decision& d : OneDimensional())
      for (int m = 1; m <= 10; ++m) {
        const uint32_t n = 1u << m;
        std::vector<int> count(n, 0);
        for (uint32_t i = 0; i < n; ++i) ++count[size_t(Number(3, path, i, d.stream, d.dim) * n)];
        for (uint32_t c = 0; c < n; ++c)
          ASSERT_EQ(count[c], 1) << "path " << path << " stream " << d.stream << " dim " << d.dim << ", " << n << " strata";
      }
}

// Over 64 pixels x 256 samples, the sample correlation of two independent uniforms has a
// standard deviation of 1/128 = 0.0078; 0.05 is 6.4 of them (a chance of 2e-10 each).
TEST(SobolPoints, DecisionsPixelsAndSeedsAreUncorrelated) {
  const int paths = 64, samples = 256;
  std::vector<Decision> dims;
  for (int s = 0; s < SL_NUM_STREAMS; ++s)
    for (int d = 0; d < 14; ++d) dims.push_back({s, d});
  auto column = [&](uint32_t seed, int path_offset, const Decision& d) {
    std::vector<double> c;
    for (int p = 0; p < paths; ++p)
      for (int i = 0; i < samples; ++i) c.push_back(Number(seed, uint32_t(p + path_offset), uint32_t(i), d.stream, d.dim));
    return c;
  };
  std::vector<std::vector<double>> cols;
  for (const Decision& d : dims) cols.push_back(column(1, 0, d));
  double worst = 0;
  for (size_t a = 0; a < cols.size(); ++a) {
    double mean = 0, var = 0;
    for (double x : cols[a]) mean += x;
    mean /= cols[a].size();
    for (double x : cols[a]) var += (x - mean) * (x - mean);
    var /= cols[a].size();
    EXPECT_NEAR(mean, 0.5, 0.01) << "stream " << dims[a].stream << " dim " << dims[a].dim;
    EXPECT_NEAR(var, 1.0 / 12.0, 0.003) << "stream " << dims[a].stream << " dim " << dims[a].dim;
    for (size_t b = a + 1; b < cols.size(); ++b) {
      const double r = Pearson(cols[a], cols[b]);
      worst = std::max(worst, std::fabs(r));
      EXPECT_LT(std::fabs(r), 0.05) << "streams " << dims[a].stream << "/" << dims[b].stream << ", dims " << dims[a].dim
                                   << "/" << dims[b].dim;
    }
    // The same decision in the neighbouring pixel, and under another seed.
    EXPECT_LT(std::fabs(Pearson(cols[a], column(1, 1, dims[a]))), 0.05) << "pixels, dim " << dims[a].dim;
    EXPECT_LT(std::fabs(Pearson(cols[a], column(2, 0, dims[a]))), 0.05) << "seeds, dim " << dims[a].dim;
  }
  std::printf("largest |correlation| between decisions: %.4f\n", worst);
}
