// Multiplexed Metropolis light transport (Hachisuka et al. 2014) on the device: the host
// side of kernels/mmlt.cl.
//
//  1. Bootstrap: `settings.bootstrap` independent paths, spread evenly over the path
//     lengths MMLT renders (1 .. max_depth + 1 segments, or 3 .. for --mmlt-light
//     indirect). Their mean target per length is b_n, the normalisation of that length's
//     chains; b = sum of b_n.
//  2. Chains: `settings.chains` of them, n_n = round(chains x b_n / b) per length (at
//     least one wherever b_n > 0, so no length that carries light is left out). Each
//     starts from a bootstrap path of its length picked with probability proportional to
//     its target, replayed on the device from the same hash numbers: the start states
//     are distributed as the target (up to the bootstrap's finite size), with no
//     burn-in to discard.
//  3. Mutations in passes against the budget; every chain of length n splats with
//     b_n / n_n, so the film divided by (mutations per chain / pixels) is the image.
#include "render/session.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <random>
#include <stdexcept>

namespace selmlt {

namespace {

// Bootstrap launches are bounded so that one launch stays short (GPU watchdogs).
constexpr long kBootstrapLaunch = 1 << 16;
// Under a time budget the bootstrap runs for this share of it, up to this many paths.
constexpr double kBootstrapShare = 0.05;
constexpr long kBootstrapCap = 1L << 24;
constexpr long kDefaultBootstrap = 100000;
constexpr long kChainsPerComputeUnit = 1024;

struct LengthEstimate {
  double sum = 0, sum2 = 0;
  long count = 0;
  double Mean() const { return count ? sum / double(count) : 0.0; }
  double Variance() const {
    if (count < 2) return 0.0;
    double m = Mean();
    return std::max(0.0, (sum2 / double(count) - m * m) * double(count) / double(count - 1));
  }
};

}  // namespace

void RenderMmlt(RenderSession& s) {
  const RenderSettings& st = s.settings;
  const size_t pixels = size_t(s.film->width) * s.film->height;
  RenderStats::Mmlt& ms = s.stats.mmlt;
  auto t_start = std::chrono::steady_clock::now();

  if (st.chains < 0) throw std::invalid_argument("--chains must be at least 1");
  // By default 1024 chains per compute unit: enough work items for a GPU, and on a CPU
  // few enough that each chain runs long. Measured on 2 CPU cores, 256x256, 60 s,
  // relMSE over seeds 0, 1, 2 (bench/RESULTS.md): CornellBox-Sphere 2048 chains 1.9e-2,
  // 6.7e-3, 5.8e-3 against 8192 chains 7.1e-2, 1.8e-2, 7.1e-3 (chains that start on a
  // rare bright path need many mutations to leave it); the Cornell box 2.3e-3 against
  // 1.8e-3 (fewer chains balance the two cores less well: 1.5 against 1.9 M mutations/s).
  const long num_chains_wanted =
      st.chains > 0 ? st.chains : std::max<long>(kChainsPerComputeUnit, kChainsPerComputeUnit * s.dc.info.compute_units);
  if (!(st.large_step >= 0 && st.large_step <= 1)) throw std::invalid_argument("--large-step must be in [0, 1]");
  if (!(st.small_step > 0 && st.small_step < 1))
    throw std::invalid_argument("the small-step size must be in (0, 1)");
  if (st.mmlt_light != "all" && st.mmlt_light != "indirect")
    throw std::invalid_argument("--mmlt-light must be 'all' or 'indirect', not '" + st.mmlt_light + "'");
  if (st.bootstrap < 0) throw std::invalid_argument("--bootstrap must be at least 1");
  if (st.mutations_per_pixel < 0) throw std::invalid_argument("--mutations-per-pixel must be positive");

  std::vector<float> alpha = st.importance;
  if (alpha.empty()) alpha.assign(pixels, 1.0f);
  if (alpha.size() != pixels)
    throw std::invalid_argument("the importance has " + std::to_string(alpha.size()) + " pixels, the image " +
                                std::to_string(pixels));
  for (float a : alpha)
    if (!(a > 0.0f && a <= 1.0f)) throw std::invalid_argument("importance values must lie in (0, 1]");

  const int min_length = st.mmlt_light == "indirect" ? SL_DIRECT_MAX_LENGTH + 1 : 1;
  const int max_length = st.max_depth + 1;
  s.mmlt_chains = 0;
  if (min_length > max_length) {
    std::fprintf(stderr, "mmlt: no path of three segments or more within --max-depth %d: nothing to render\n",
                 st.max_depth);
    return;
  }
  const int num_lengths = max_length - min_length + 1;

  cl::Context& ctx = s.dc.context;
  cl::CommandQueue& q = s.dc.queue;
  cl::Buffer importance;
  try {
    importance = cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, pixels * sizeof(float), alpha.data());
  } catch (const cl::Error& e) {
    throw ClFailure("allocating the importance buffer", e);
  }

  // ---- 1. bootstrap -------------------------------------------------------------------
  // At least settings.bootstrap paths; under a time budget it goes on for a share of the
  // budget (b's error scales the whole image, and a bootstrap path costs no more than a
  // mutation), up to a cap that bounds host memory. By default 100 per chain: a chain
  // that starts on a rare bright path (a lamp's glint in a mirror) can stay there for
  // thousands of mutations, so the share of chains that start on such paths must already
  // be close to their share of b; with 12 bootstrap paths per chain the glints of
  // CornellBox-Sphere's mirror ball got no chain in most renders (measured: 0.4 x their
  // brightness, the walls 1.15 x).
  const long per_round = (kBootstrapLaunch / num_lengths) * num_lengths;
  const long want_boot = st.bootstrap > 0 ? st.bootstrap : std::max<long>(kDefaultBootstrap, 100L * num_chains_wanted);
  const long min_boot = (std::max<long>(want_boot, num_lengths) + num_lengths - 1) / num_lengths * num_lengths;
  const long max_boot = std::max(min_boot, (kBootstrapCap / per_round) * per_round);
  std::vector<float> boot;
  double program_before = s.stats.program_seconds;
  {
    cl::Program program = s.Program("mmlt.cl", "-DSL_SOURCE_HASH");
    cl::Kernel k(program, "mmlt_bootstrap");
    cl::Buffer out;
    try {
      out = cl::Buffer(ctx, CL_MEM_WRITE_ONLY, per_round * sizeof(float));
    } catch (const cl::Error& e) {
      throw ClFailure("allocating the bootstrap buffer", e);
    }
    int a = s.dscene.SetArgs(k);
    k.setArg(a++, importance);
    k.setArg(a++, out);
    k.setArg(a++, cl_int(min_length));
    k.setArg(a++, cl_int(num_lengths));
    k.setArg(a++, cl_uint(st.seed));
    const size_t local = s.work_group_size;
    auto t_boot = std::chrono::steady_clock::now();
    for (long first = 0; first < max_boot; first += per_round) {
      if (first >= min_boot && !(st.time_seconds > 0 && Seconds(t_boot) < kBootstrapShare * st.time_seconds)) break;
      long count = std::min(per_round, (st.time_seconds > 0 ? max_boot : min_boot) - first);
      k.setArg(a, cl_uint(first));
      k.setArg(a + 1, cl_uint(count));
      boot.resize(first + count);
      try {
        q.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange((count + local - 1) / local * local), cl::NDRange(local));
        q.enqueueReadBuffer(out, CL_TRUE, 0, count * sizeof(float), boot.data() + first);
      } catch (const cl::Error& e) {
        throw ClFailure("running mmlt_bootstrap", e);
      }
    }
  }
  const long nboot = long(boot.size());
  std::vector<LengthEstimate> est(max_length + 1);
  for (long i = 0; i < nboot; ++i) {
    LengthEstimate& e = est[min_length + i % num_lengths];
    double f = boot[i];
    if (!std::isfinite(f) || f < 0) f = boot[i] = 0;  // the kernel never writes these; stay safe
    e.sum += f;
    e.sum2 += f * f;
    ++e.count;
  }
  double b = 0, var_b = 0;
  ms.b_per_length.assign(max_length + 1, 0.0);
  for (int n = min_length; n <= max_length; ++n) {
    ms.b_per_length[n] = est[n].Mean();
    b += est[n].Mean();
    if (est[n].count > 0) var_b += est[n].Variance() / double(est[n].count);
  }
  ms.b = ms.bootstrap_b = b;
  ms.b_stderr = ms.bootstrap_b_stderr = std::sqrt(var_b);
  ms.bootstrap_paths = nboot;

  // ---- 2. chains ------------------------------------------------------------------------
  // n_n = round(N b_n / b) chains per length, at least one where b_n > 0. A length whose
  // share is below one chain (N b_n / b < n_n) gets a duty cycle p_n = N b_n / (b n_n): its
  // chains make that fraction of the mutations (and splat 1/p_n more each), so that the
  // long lengths with one chain and almost no light do not take the time of the short
  // ones (at 2048 chains and 64 lengths they took a quarter of it).
  ms.chains_per_length.assign(max_length + 1, 0);
  std::vector<float> duty(max_length + 1, 0.0f);
  std::vector<MmltChain> chains;
  if (b > 0) {
    std::mt19937_64 rng(0x9e3779b97f4a7c15ull ^ st.seed);
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    long coord_offset = 0;
    for (int n = min_length; n <= max_length; ++n) {
      const LengthEstimate& e = est[n];
      if (!(e.sum > 0)) continue;
      const double share = double(num_chains_wanted) * e.Mean() / b;
      long count = std::max<long>(1, std::lround(share));
      ms.chains_per_length[n] = count;
      duty[n] = float(std::min(1.0, share / double(count)));
      // Start states with probability proportional to their target: sorted uniforms
      // against one sweep of the running sum over this length's bootstrap paths.
      std::vector<double> u(count);
      for (double& x : u) x = uni(rng) * e.sum;
      std::sort(u.begin(), u.end());
      long i = n - min_length, last_nonzero = -1;
      double run = 0;
      size_t next = 0;
      for (; i < nboot && next < u.size(); i += num_lengths) {
        if (boot[i] <= 0) continue;
        run += boot[i];
        last_nonzero = i;
        while (next < u.size() && u[next] < run) {
          MmltChain ch{};
          ch.bootstrap_index = sl_uint(i);
          chains.push_back(ch);
          ++next;
        }
      }
      for (; next < u.size(); ++next) {  // rounding at the top end of the sum
        MmltChain ch{};
        ch.bootstrap_index = sl_uint(last_nonzero);
        chains.push_back(ch);
      }
      for (size_t c = chains.size() - count; c < chains.size(); ++c) {
        MmltChain& ch = chains[c];
        ch.length = n;
        ch.coord_offset = sl_int(coord_offset);
        ch.key = sl_path_key(st.seed, sl_uint(c), 0xc4a1c4a1u);
        coord_offset += SL_NUM_STREAMS * sl_pss_stride(n);
        if (coord_offset > 0x7fffffffL) throw std::invalid_argument("too many MMLT chains for one coordinate buffer");
      }
    }
  }
  ms.chains = long(chains.size());
  if (chains.empty()) {
    std::fprintf(stderr, "mmlt: no bootstrap path of %d..%d segments carries light: the image is black\n", min_length,
                 max_length);
    s.stats.render_seconds = Seconds(t_start);
    return;
  }
  const long total_coords = chains.back().coord_offset + SL_NUM_STREAMS * sl_pss_stride(chains.back().length);
  cl::Buffer chain_buf, coords;
  try {
    chain_buf = cl::Buffer(ctx, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, chains.size() * sizeof(MmltChain),
                           chains.data());
    coords = cl::Buffer(ctx, CL_MEM_READ_WRITE, size_t(total_coords) * sizeof(PssCoord));
  } catch (const cl::Error& e) {
    throw ClFailure("allocating " + std::to_string(chains.size()) + " MMLT chains", e);
  }
  ms.device_bytes = chains.size() * sizeof(MmltChain) + size_t(total_coords) * sizeof(PssCoord);
  s.stats.device_bytes += ms.device_bytes + pixels * sizeof(float);

  cl::Program program = s.Program("mmlt.cl", "-DSL_SOURCE_PSS");
  const size_t local = s.work_group_size;
  const size_t global = (chains.size() + local - 1) / local * local;
  const cl_int num_chains = cl_int(chains.size());
  {
    cl::Kernel k(program, "mmlt_start");
    int a = s.dscene.SetArgs(k);
    k.setArg(a++, chain_buf);
    k.setArg(a++, coords);
    k.setArg(a++, importance);
    k.setArg(a++, cl_uint(st.seed));
    k.setArg(a++, num_chains);
    try {
      q.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(global), cl::NDRange(local));
      q.finish();
    } catch (const cl::Error& e) {
      throw ClFailure("running mmlt_start", e);
    }
  }
  // Bootstrap and start, without the program builds (reported apart).
  ms.bootstrap_seconds = Seconds(t_start) - (s.stats.program_seconds - program_before);
  s.mmlt_chains = long(chains.size());
  s.mmlt_effective_chains = 0;

  // ---- 3. mutations -----------------------------------------------------------------------
  cl::Kernel k(program, "mmlt_mutate");
  int a = s.dscene.SetArgs(k);
  k.setArg(a++, chain_buf);
  k.setArg(a++, coords);
  k.setArg(a++, importance);
  const int scale_arg = a++;
  const int duty_arg = a++;
  k.setArg(a++, s.film->splat_direct);
  k.setArg(a++, s.film->splat_indirect);
  k.setArg(a++, num_chains);
  const int mutations_arg = a++;
  k.setArg(a++, cl_float(st.large_step));
  k.setArg(a++, cl_float(st.small_step));

  // b_n, refined after every pass by the chains' large steps: each is an independent
  // uniform sample of primary sample space, as a bootstrap path is, and there are far
  // more of them (b's error scales a whole length's image, so it matters). A pass splats
  // with the estimate made before it; at read-back each layer (direct: lengths 1-2,
  // indirect: the rest) is scaled from the sum of the estimates its passes used to the
  // latest one, so the image carries the best b there is (the lengths within a layer
  // keep the weights their passes had).
  std::vector<float> length_scale(max_length + 1, 0.0f);
  // Sum over passes of b_n x mutations per (full-duty) chain: what length n has splatted.
  std::vector<double> used(max_length + 1, 0.0);
  auto update_gain = [&](long mutations_per_chain) {
    double want[2] = {0, 0}, got[2] = {0, 0};
    for (int n = min_length; n <= max_length; ++n) {
      int layer = n <= SL_DIRECT_MAX_LENGTH ? 0 : 1;
      want[layer] += ms.b_per_length[n] * double(mutations_per_chain);
      got[layer] += used[n];
    }
    for (int layer = 0; layer < 2; ++layer) s.splat_gain[layer] = got[layer] > 0 ? want[layer] / got[layer] : 1.0;
  };
  auto update_normalisation = [&](bool read_chains) {
    if (read_chains) q.enqueueReadBuffer(chain_buf, CL_TRUE, 0, chains.size() * sizeof(MmltChain), chains.data());
    std::vector<LengthEstimate> all = est;
    for (const MmltChain& ch : chains) {
      LengthEstimate& e = all[ch.length];
      e.sum += ch.large_sum;
      e.sum2 += ch.large_sum2;
      e.count += ch.large_proposed;
    }
    double bsum = 0, var = 0;
    for (int n = min_length; n <= max_length; ++n) {
      ms.b_per_length[n] = all[n].Mean();
      bsum += all[n].Mean();
      if (all[n].count > 0) var += all[n].Variance() / double(all[n].count);
      long cn = ms.chains_per_length[n];
      length_scale[n] = cn > 0 ? float(all[n].Mean() / (double(cn) * double(duty[n]))) : 0.0f;
    }
    ms.b = bsum;
    ms.b_stderr = std::sqrt(var);
    ms.b_samples = 0;
    for (int n = min_length; n <= max_length; ++n) ms.b_samples += all[n].count;
  };
  update_normalisation(false);
  cl::Buffer scale_buf;
  try {
    scale_buf = cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, length_scale.size() * sizeof(float),
                           length_scale.data());
  } catch (const cl::Error& e) {
    throw ClFailure("allocating the MMLT normalisation", e);
  }
  k.setArg(scale_arg, scale_buf);
  cl::Buffer duty_buf;
  try {
    duty_buf = cl::Buffer(ctx, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, duty.size() * sizeof(float), duty.data());
  } catch (const cl::Error& e) {
    throw ClFailure("allocating the MMLT duty cycles", e);
  }
  k.setArg(duty_arg, duty_buf);
  double effective_chains = 0;  // chains weighted by their duty: mutations per pass / count
  for (int n = min_length; n <= max_length; ++n) effective_chains += double(ms.chains_per_length[n]) * duty[n];
  s.mmlt_effective_chains = effective_chains;

  PassPlan plan;
  plan.unit = "mutations/px";
  plan.rate_unit = "mutations";
  plan.work_per_count = effective_chains;
  plan.shown_per_count = effective_chains / double(pixels);
  plan.max_per_pass = 1 << 16;
  if (st.time_seconds > 0) {
    plan.budget_seconds = std::max(0.01, st.time_seconds - ms.bootstrap_seconds);
  } else {
    double mpp = st.mutations_per_pixel > 0 ? st.mutations_per_pixel : 16.0;
    plan.target = std::max<long>(1, std::lround(std::ceil(mpp * double(pixels) / effective_chains)));
  }
  if (st.mutations_per_pixel > 0 && st.time_seconds > 0)
    plan.target = std::max<long>(1, std::lround(std::ceil(st.mutations_per_pixel * double(pixels) / effective_chains)));
  PassLoop loop(s, "mmlt", plan);
  loop.Run([&](long first, long count) {
    k.setArg(mutations_arg, cl_uint(count));
    try {
      q.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(global), cl::NDRange(local));
      q.finish();
      for (int n = min_length; n <= max_length; ++n) used[n] += ms.b_per_length[n] * double(count);
      update_normalisation(true);
      update_gain(first + count);
      q.enqueueWriteBuffer(scale_buf, CL_TRUE, 0, length_scale.size() * sizeof(float), length_scale.data());
    } catch (const cl::Error& e) {
      throw ClFailure("running mmlt_mutate", e);
    }
  });
  s.stats.render_seconds += ms.bootstrap_seconds;

  if (std::getenv("SELMLT_DEBUG_MMLT"))
    for (int n = min_length; n <= max_length; ++n)
      std::fprintf(stderr, "length %d: b %.6g chains %ld bootstrap mean %.6g\n", n, ms.b_per_length[n],
                   ms.chains_per_length[n], est[n].Mean());
  // ---- statistics (the chains were read after the last pass) --------------------------------
  double lp = 0, la = 0, sp = 0, sa = 0;
  for (const MmltChain& ch : chains) {
    lp += ch.large_proposed;
    la += ch.large_accepted;
    sp += ch.small_proposed;
    sa += ch.small_accepted;
    ms.max_rejection_run = std::max<long>(ms.max_rejection_run, long(ch.max_rejection_run));
    const float v[6] = {ch.current.x, ch.current.y, ch.current.z, ch.current.w, ch.large_sum, ch.large_sum2};
    bool ok = ch.pixel >= 0;
    for (float x : v) ok = ok && std::isfinite(x) && x >= 0;
    ms.nonfinite_chain_values += !ok;
  }
  ms.large_acceptance = lp > 0 ? la / lp : 0;
  ms.small_acceptance = sp > 0 ? sa / sp : 0;
}

}  // namespace selmlt
