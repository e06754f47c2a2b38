#include "scale/merge.h"

#include <selmlt/device_types.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace selmlt {

namespace {

// The direct layer holds paths of up to this many segments, as the kernels split them.
constexpr size_t kDirectMaxLength = SL_DIRECT_MAX_LENGTH;

// Every member's text (up to kChars bytes each), through a gather of doubles.
constexpr size_t kChars = 200;
std::vector<std::string> GatherText(Team& team, const std::string& mine) {
  std::vector<double> v(kChars, 0.0);
  for (size_t i = 0; i < std::min(kChars, mine.size()); ++i) v[i] = double(static_cast<unsigned char>(mine[i]));
  std::vector<double> all = team.Gather(v);
  std::vector<std::string> out(size_t(team.Size()));
  for (size_t m = 0; m < out.size(); ++m)
    for (size_t i = 0; i < kChars && all[m * kChars + i] > 0; ++i) out[m] += char(int(all[m * kChars + i]));
  return out;
}

void WeightedMean(Team& team, double weight, std::vector<std::pair<Image*, double>> images) {
  size_t n = 1;
  for (auto& im : images) n += im.first->data.size();
  std::vector<double> sum(n, 0.0);
  sum[0] = weight;
  size_t k = 1;
  for (auto& [im, factor] : images)
    for (float v : im->data) sum[k++] = weight * factor * double(v);
  team.SumAll(sum);
  const double total = sum[0];
  k = 1;
  for (auto& im : images)
    for (float& v : im.first->data) v = total > 0 ? float(sum[k++] / total) : (k++, 0.0f);
}

}  // namespace

void MergeImages(Team& team, double weight, const std::vector<Image*>& images) {
  if (!team.Shared()) return;
  std::vector<std::pair<Image*, double>> w;
  for (Image* im : images) w.push_back({im, 1.0});
  WeightedMean(team, weight, w);
}

void MergeMmlt(Team& team, RenderStats::Mmlt& m, size_t num_lengths, double mutations, Image* direct,
               Image* indirect) {
  if (!team.Shared()) return;
  // Pool the per-length estimates: sums, sums of squares and counts.
  std::vector<double> est(3 * num_lengths, 0.0);
  auto own_b = [&](size_t n) { return n < m.b_per_length.size() ? m.b_per_length[n] : 0.0; };
  for (size_t n = 0; n < num_lengths && n < m.b_count_per_length.size(); ++n) {
    est[n] = m.b_sum_per_length[n];
    est[num_lengths + n] = m.b_sum2_per_length[n];
    est[2 * num_lengths + n] = double(m.b_count_per_length[n]);
  }
  double own_layer[2] = {0, 0};
  for (size_t n = 0; n < num_lengths; ++n) own_layer[n <= kDirectMaxLength ? 0 : 1] += own_b(n);
  team.SumAll(est);
  double pooled_layer[2] = {0, 0}, b = 0, var = 0;
  m.b_per_length.assign(num_lengths, 0.0);
  m.b_sum_per_length.assign(num_lengths, 0.0);
  m.b_sum2_per_length.assign(num_lengths, 0.0);
  m.b_count_per_length.assign(num_lengths, 0);
  long samples = 0;
  for (size_t n = 0; n < num_lengths; ++n) {
    const double sum = est[n], sum2 = est[num_lengths + n], count = est[2 * num_lengths + n];
    m.b_sum_per_length[n] = sum;
    m.b_sum2_per_length[n] = sum2;
    m.b_count_per_length[n] = long(count);
    samples += long(count);
    if (count <= 0) continue;
    const double mean = sum / count;
    m.b_per_length[n] = mean;
    pooled_layer[n <= kDirectMaxLength ? 0 : 1] += mean;
    b += mean;
    if (count > 1) var += std::max(0.0, (sum2 / count - mean * mean) * count / (count - 1)) / count;
  }
  m.b = b;
  m.b_stderr = std::sqrt(var);
  m.b_samples = samples;
  const double f_direct = own_layer[0] > 0 ? pooled_layer[0] / own_layer[0] : 0.0;
  const double f_indirect = own_layer[1] > 0 ? pooled_layer[1] / own_layer[1] : 0.0;
  // A member whose bootstrap found no light in a layer estimates it as black: it keeps
  // its weight (it is one of the job's estimates), with nothing to rescale.
  WeightedMean(team, mutations, {{direct, f_direct}, {indirect, f_indirect}});
}

void MergeStats(Team& team, RenderStats& s) {
  s.job.members = team.Size();
  s.job.ranks = team.Ranks();
  if (!team.Shared()) {
    s.job.devices = {s.device};
    return;
  }
  RenderStats::Mmlt& m = s.mmlt;
  const double mutations = m.mutations_per_pixel;
  // Summed, then the largest, then weighted by mutations.
  const std::vector<double> mine = {double(s.spp), s.paths_per_second, double(s.launches), double(s.device_bytes),
                                    double(s.nonfinite_film_values), double(m.chains), double(m.bootstrap_paths),
                                    m.mutations_per_pixel, m.mutations_per_second, double(m.nonfinite_chain_values),
                                    double(m.device_bytes), double(s.selective.omc_spp), double(m.mutations_per_chain),
                                    // largest:
                                    s.render_seconds, s.setup_seconds, s.program_seconds, s.longest_launch_seconds,
                                    m.bootstrap_seconds, double(m.max_rejection_run), s.selective.omc_seconds,
                                    s.selective.mcmc_seconds, s.interrupted ? 1.0 : 0.0,
                                    s.program_from_cache ? 0.0 : 1.0,
                                    // weighted:
                                    mutations * m.large_acceptance, mutations * m.small_acceptance,
                                    // the bootstrap's b, pooled by paths (its error: of a mean of means)
                                    double(m.bootstrap_paths) * m.bootstrap_b,
                                    std::pow(double(m.bootstrap_paths) * m.bootstrap_b_stderr, 2),
                                    // largest:
                                    double(s.job.exchanges), s.job.exchange_seconds};
  const size_t k = mine.size();
  const std::vector<double> all = team.Gather(mine);
  std::vector<double> sum(k, 0.0), max(k, 0.0);
  for (int i = 0; i < team.Size(); ++i)
    for (size_t j = 0; j < k; ++j) {
      sum[j] += all[size_t(i) * k + j];
      max[j] = std::max(max[j], all[size_t(i) * k + j]);
    }
  s.spp = long(sum[0]);
  s.paths_per_second = sum[1];
  s.launches = long(sum[2]);
  s.device_bytes = size_t(sum[3]);
  s.nonfinite_film_values = size_t(sum[4]);
  m.chains = long(sum[5]);
  m.bootstrap_paths = long(sum[6]);
  m.mutations_per_pixel = sum[7];
  m.mutations_per_second = sum[8];
  m.nonfinite_chain_values = size_t(sum[9]);
  m.device_bytes = size_t(sum[10]);
  s.selective.omc_spp = long(sum[11]);
  m.mutations_per_chain = long(max[12]);  // per chain: the most any device ran
  s.render_seconds = max[13];
  s.setup_seconds = max[14];
  s.program_seconds = max[15];
  s.longest_launch_seconds = max[16];
  m.bootstrap_seconds = max[17];
  m.max_rejection_run = long(max[18]);
  s.selective.omc_seconds = max[19];
  s.selective.mcmc_seconds = max[20];
  s.interrupted = max[21] > 0;
  s.program_from_cache = max[22] == 0;
  m.large_acceptance = sum[7] > 0 ? sum[23] / sum[7] : 0;
  m.small_acceptance = sum[7] > 0 ? sum[24] / sum[7] : 0;
  m.bootstrap_b = sum[6] > 0 ? sum[25] / sum[6] : 0;
  m.bootstrap_b_stderr = sum[6] > 0 ? std::sqrt(sum[26]) / sum[6] : 0;
  s.job.exchanges = long(max[27]);
  s.job.exchange_seconds = max[28];
  std::string me = s.device;
  if (team.Ranks() > 1) me = "rank " + std::to_string(team.Rank()) + " (" + World().host + "): " + me;
  std::vector<std::string> names = GatherText(team, me);
  s.job.devices.clear();
  s.device.clear();
  for (int i = 0; i < team.Size(); ++i) {
    // A member that left sends nothing (an empty name): its own process reports it.
    if (names[size_t(i)].empty()) continue;
    s.job.devices.push_back(names[size_t(i)]);
    s.device += (s.device.empty() ? "" : "; ") + names[size_t(i)];
  }
  s.device = std::to_string(s.job.devices.size()) + " devices: " + s.device;
  // Each member's share of the job's work: samples (OMC; the selective method's OMC
  // part), else mutations. Balanced by rate, a faster device has the larger share.
  const size_t share_of = sum[0] > 0 ? 0 : sum[11] > 0 ? 11 : 7;
  s.job.work_shares.clear();
  for (int i = 0; i < team.Size(); ++i)
    if (!names[size_t(i)].empty())
      s.job.work_shares.push_back(sum[share_of] > 0 ? all[size_t(i) * k + share_of] / sum[share_of] : 0.0);
}

}  // namespace selmlt
