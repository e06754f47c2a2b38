// The MMLT chain population: bootstrap, placement, start and mutation launches
// (src/render/mmlt_chains.h explains the steps).
#include "render/mmlt_chains.h"

#include "cl/device_calls.h"
#include "render/mmlt_wavefront.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <stdexcept>
#include <string>


namespace selmlt {

namespace {

// Bootstrap launches are bounded so that one launch stays short (GPU watchdogs).
constexpr long kBootstrapLaunch = 1 << 16;
constexpr long kBootstrapCap = 1L << 24;  // bounds host memory under a time budget
constexpr long kDefaultBootstrap = 100000;
// The fewest default bootstrap paths per path length, however small the render: b_n from
// fewer would often miss a length that carries a few percent of the light (a length with
// no light in its bootstrap gets no chain, and its light is missing from the image).
constexpr long kMinBootstrapPerLength = 256;
constexpr long kChainsPerComputeUnit = 1024;

// The chains' coordinate layout (MmltChain.coord_step): each chain's together (the
// default: as fast or 1-3 % faster on PoCL's CPU device, bench/RESULTS.md "MMLT
// chain-state layout") or interleaved across the chains of a length, which a GPU's
// coalesced loads may prefer; SELMLT_MMLT_COORDS=chain|interleaved, a developer knob for
// measuring it (bench/gpu.sh runs both).
bool InterleavedCoordinates() {
  const char* v = std::getenv("SELMLT_MMLT_COORDS");
  if (!v || !*v || std::string(v) == "chain") return false;
  if (std::string(v) == "interleaved") return true;
  throw std::invalid_argument(std::string("SELMLT_MMLT_COORDS=") + v + ": 'chain' or 'interleaved'");
}

// The bootstrap's progress line (render/progress.h): a bootstrap of the default size at a
// large resolution takes seconds before the first mutation, and a user should see what the
// wait is. Nothing for one that ends within a second.
class BootstrapProgress {
 public:
  BootstrapProgress(const RenderSession& s, std::chrono::steady_clock::time_point start)
      : line_(s.settings.progress && (!s.team.Shared() || s.team.Leader())), label_(MethodName(s.settings.method)),
        start_(start) {}
  void Report(long done, long target, bool final) {
    const double elapsed = Seconds(start_);
    if (final ? !line_.Printed() : elapsed < 1.0 || !line_.Due()) return;
    line_.Print(std::string(label_) + " bootstrap  " + std::to_string(done) + "/" + std::to_string(std::max(done, target)) +
                    " paths  elapsed " + Fixed1(elapsed) + " s",
                final);
  }

 private:
  static std::string Fixed1(double x) {
    char b[32];
    std::snprintf(b, sizeof b, "%.1f", x);
    return b;
  }
  ProgressLine line_;
  const char* label_;
  std::chrono::steady_clock::time_point start_;
};

cl::Buffer ReadOnlyCopy(DeviceContext& dc, const std::vector<float>& v, const char* what) {
  return AllocateBuffer(dc, CL_MEM_READ_ONLY, v.size() * sizeof(float), what, v.data());
}

}  // namespace

void ValidateMmltSettings(const RenderSettings& st) {
  if (st.chains < 0) throw std::invalid_argument("--chains must be at least 1");
  if (!(st.large_step >= 0 && st.large_step <= 1)) throw std::invalid_argument("--large-step must be in [0, 1]");
  if (!(st.small_step > 0 && st.small_step < 1)) throw std::invalid_argument("the small-step size must be in (0, 1)");
  if (st.bootstrap < 0) throw std::invalid_argument("--bootstrap must be at least 1");
  if (st.mutations_per_pixel < 0) throw std::invalid_argument("--mutations-per-pixel must be positive");
}

double MmltChains::LengthEstimate::Variance() const {
  if (count < 2) return 0.0;
  double m = Mean();
  return std::max(0.0, (sum2 / double(count) - m * m) * double(count) / double(count - 1));
}

MmltChains::MmltChains(RenderSession& s, const MmltConfig& config) : s_(s), cfg_(config) {
  const KernelDesign design = KernelDesignFromEnvironment();  // a bad knob fails before any work
  const RenderSettings& st = s.settings;
  RenderStats::Mmlt& ms = s.stats.mmlt;
  cl::CommandQueue& q = s.dc.queue;
  auto t_start = std::chrono::steady_clock::now();
  const int min_length = cfg_.min_length, max_length = cfg_.max_length;
  const int num_lengths = max_length - min_length + 1;
  // By default 1024 chains per compute unit: enough work items for a GPU, and on a CPU
  // few enough that each chain runs long. Measured on 2 CPU cores, 256x256, 60 s,
  // relMSE over seeds 0, 1, 2 (bench/RESULTS.md): CornellBox-Sphere 2048 chains 1.9e-2,
  // 6.7e-3, 5.8e-3 against 8192 chains 7.1e-2, 1.8e-2, 7.1e-3 (chains that start on a
  // rare bright path need many mutations to leave it); the Cornell box 2.3e-3 against
  // 1.8e-3 (fewer chains balance the two cores less well: 1.5 against 1.9 M mutations/s).
  const long num_chains_wanted =
      cfg_.chains > 0 ? cfg_.chains : std::max<long>(kChainsPerComputeUnit, kChainsPerComputeUnit * s.dc.info.compute_units);

  // ---- 1. bootstrap -------------------------------------------------------------------
  // At least cfg.bootstrap paths, then on for cfg.bootstrap_seconds (b's error scales the
  // whole image, and a bootstrap path costs no more than a mutation), up to a cap. By
  // default 100 per chain: a chain that starts on a rare bright path (a lamp's glint in
  // a mirror) can stay there for thousands of mutations, so the share of chains that
  // start on such paths must already be close to their share of b; with 12 bootstrap
  // paths per chain the glints of CornellBox-Sphere's mirror ball got no chain in most
  // renders (measured: 0.4 x their brightness, the walls 1.15 x). A render with fewer
  // mutations than that gets a bootstrap of its own size (MmltConfig): a 16x16 preview
  // then starts in a fraction of a second instead of after 200,000 paths, and its
  // chains' start states are as good as its few mutations can use.
  const long per_round = (kBootstrapLaunch / num_lengths) * num_lengths;
  const auto whole_lengths = [&](long n) { return (std::max<long>(n, num_lengths) + num_lengths - 1) / num_lengths * num_lengths; };
  const bool default_size = cfg_.bootstrap <= 0;
  const long floor_boot = whole_lengths(kMinBootstrapPerLength * num_lengths);
  long want_boot = default_size ? long(double(std::max<long>(kDefaultBootstrap, 100L * num_chains_wanted)) *
                                       std::clamp(cfg_.bootstrap_fraction, 0.0, 1.0))
                                : cfg_.bootstrap;
  if (default_size && cfg_.expected_mutations > 0) want_boot = std::min(want_boot, cfg_.expected_mutations);
  want_boot = whole_lengths(default_size ? std::max(want_boot, floor_boot) : want_boot);
  // Paths always run; a default-size bootstrap under a time budget needs only the floor
  // and goes on to want_boot while bootstrap_max_seconds last.
  const bool time_bound = default_size && cfg_.bootstrap_max_seconds > 0;
  const long min_boot = time_bound ? std::min(want_boot, floor_boot) : want_boot;
  // This member's bootstrap paths and chains are numbered from its stream base
  // (scale/streams.h), so that no two devices of a job replay the same path.
  const uint64_t base = s.streams.base;
  const long cap = long(std::min<uint64_t>(uint64_t(kBootstrapCap), s.streams.size));
  const long max_boot = std::max(want_boot, (cap / per_round) * per_round);
  if (uint64_t(max_boot) > s.streams.size)
    throw std::invalid_argument("--bootstrap " + std::to_string(max_boot) + " is more than one device's share of "
                                "the path indices (" + std::to_string(s.streams.size) + ")");
  std::vector<float> boot;
  double program_before = s.stats.program_seconds;
  {
    cl::Program program = s.Program("mmlt.cl", "-DSL_SOURCE_HASH");
    cl::Kernel k(program, "mmlt_bootstrap");
    cl::Buffer out = AllocateBuffer(s.dc, CL_MEM_WRITE_ONLY, per_round * sizeof(float), "the bootstrap buffer");
    int a = s.dscene.SetArgs(k);
    k.setArg(a++, cfg_.importance);
    k.setArg(a++, out);
    k.setArg(a++, cl_int(min_length));
    k.setArg(a++, cl_int(num_lengths));
    k.setArg(a++, cl_uint(st.seed));
    const size_t local = s.work_group_size;
    auto t_boot = std::chrono::steady_clock::now();
    BootstrapProgress bootstrap_progress(s, t_boot);
    const bool timed = cfg_.bootstrap_seconds > 0;
    for (long first = 0; first < max_boot;) {
      const double t = Seconds(t_boot);
      const bool required = first < min_boot;
      const bool sized = first < want_boot && !(time_bound && t >= cfg_.bootstrap_max_seconds);
      const bool extended = timed && t < cfg_.bootstrap_seconds;
      if (!required && !sized && !extended) break;
      // Rounds end at min_boot and want_boot; beyond min_boot a timed bootstrap's rounds
      // double (from the floor), so that it overshoots its time by at most one round.
      long end = required ? min_boot : sized ? want_boot : max_boot;
      if (time_bound || timed) end = std::min(end, first + std::max(first, floor_boot));
      const long count = std::min(per_round, end - first);
      k.setArg(a, cl_uint(base + uint64_t(first)));
      k.setArg(a + 1, cl_uint(count));
      boot.resize(first + count);
      RunKernel(s.dc, k, size_t(count), local, "mmlt_bootstrap");
      try {
        q.enqueueReadBuffer(out, CL_TRUE, 0, count * sizeof(float), boot.data() + first);
      } catch (const cl::Error& e) {
        throw ClFailure("reading the MMLT bootstrap", e);
      }
      first += count;
      bootstrap_progress.Report(first, want_boot, false);
    }
    bootstrap_progress.Report(long(boot.size()), want_boot, true);
  }
  const long nboot = long(boot.size());
  est_.assign(max_length + 1, LengthEstimate{});
  for (long i = 0; i < nboot; ++i) {
    LengthEstimate& e = est_[min_length + long((base + uint64_t(i)) % uint64_t(num_lengths))];
    double f = boot[i];
    if (!std::isfinite(f) || f < 0) f = boot[i] = 0;  // the kernel never writes these; stay safe
    e.sum += f;
    e.sum2 += f * f;
    ++e.count;
  }
  double b = 0, var_b = 0;
  ms.b_per_length.assign(max_length + 1, 0.0);
  for (int n = min_length; n <= max_length; ++n) {
    ms.b_per_length[n] = est_[n].Mean();
    b += est_[n].Mean();
    if (est_[n].count > 0) var_b += est_[n].Variance() / double(est_[n].count);
  }
  ms.b = ms.bootstrap_b = b;
  ms.b_stderr = ms.bootstrap_b_stderr = std::sqrt(var_b);
  ms.bootstrap_paths = nboot;
  ms.b_sum_per_length.assign(max_length + 1, 0.0);
  ms.b_sum2_per_length.assign(max_length + 1, 0.0);
  ms.b_count_per_length.assign(max_length + 1, 0);
  for (int n = min_length; n <= max_length; ++n) {
    ms.b_sum_per_length[n] = est_[n].sum;
    ms.b_sum2_per_length[n] = est_[n].sum2;
    ms.b_count_per_length[n] = est_[n].count;
  }

  // ---- 2. chains ------------------------------------------------------------------------
  // n_n = round(N b_n / b) chains per length, at least one where b_n > 0. A length whose
  // share is below one chain (N b_n / b < n_n) gets a duty cycle p_n = N b_n / (b n_n): its
  // chains make that fraction of the mutations (and splat 1/p_n more each), so that the
  // long lengths with one chain and almost no light do not take the time of the short
  // ones (at 2048 chains and 64 lengths they took a quarter of it).
  ms.chains_per_length.assign(max_length + 1, 0);
  duty_.assign(max_length + 1, 0.0f);
  const bool interleave = InterleavedCoordinates();
  long coord_offset = 0;
  if (b > 0) {
    std::mt19937_64 rng(0x9e3779b97f4a7c15ull ^ st.seed);
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    for (int n = min_length; n <= max_length; ++n) {
      const LengthEstimate& e = est_[n];
      if (!(e.sum > 0)) continue;
      const double share = double(num_chains_wanted) * e.Mean() / b;
      long count = std::max<long>(1, std::lround(share));
      ms.chains_per_length[n] = count;
      duty_[n] = float(std::min(1.0, share / double(count)));
      // Start states with probability proportional to their target: sorted uniforms
      // against one sweep of the running sum over this length's bootstrap paths.
      std::vector<double> u(count);
      for (double& x : u) x = uni(rng) * e.sum;
      std::sort(u.begin(), u.end());
      // Bootstrap path i (this member's numbering) has length min_length + (base + i) mod lengths.
      long i = long((uint64_t(n - min_length) + uint64_t(num_lengths) - base % uint64_t(num_lengths)) %
                    uint64_t(num_lengths));
      long last_nonzero = -1;
      double run = 0;
      size_t next = 0;
      for (; i < nboot && next < u.size(); i += num_lengths) {
        if (boot[i] <= 0) continue;
        run += boot[i];
        last_nonzero = i;
        while (next < u.size() && u[next] < run) {
          MmltChain ch{};
          ch.bootstrap_index = sl_uint(base + uint64_t(i));
          chains_.push_back(ch);
          ++next;
        }
      }
      for (; next < u.size(); ++next) {  // rounding at the top end of the sum
        MmltChain ch{};
        ch.bootstrap_index = sl_uint(base + uint64_t(last_nonzero));
        chains_.push_back(ch);
      }
      // This length's chains take one block of coordinates, each chain's together or
      // the chains interleaved (MmltChain.coord_step, include/selmlt/device_types.h).
      const long per_chain = SL_NUM_STREAMS * sl_pss_stride(n);
      for (long j = 0; j < count; ++j) {
        const size_t c = chains_.size() - size_t(count) + size_t(j);
        MmltChain& ch = chains_[c];
        ch.length = n;
        ch.coord_offset = sl_int(coord_offset + (interleave ? j : j * per_chain));
        ch.coord_step = sl_int(interleave ? count : 1);
        ch.key = sl_path_key(st.seed, sl_uint(base + uint64_t(c)), 0xc4a1c4a1u);
      }
      coord_offset += count * per_chain;
      if (coord_offset > 0x7fffffffL) throw std::invalid_argument("too many MMLT chains for one coordinate buffer");
    }
  }
  ms.chains = long(chains_.size());
  if (chains_.empty()) {
    bootstrap_seconds_ = Seconds(t_start) - (s.stats.program_seconds - program_before);
    return;
  }
  const long total_coords = coord_offset;
  const std::string chains_what = std::to_string(chains_.size()) + " MMLT chains";
  chain_buf_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, chains_.size() * sizeof(MmltChain), "the states of " + chains_what,
                              chains_.data());
  coords_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, size_t(total_coords) * sizeof(PssCoord),
                           "the sample coordinates of " + chains_what);
  ms.device_bytes = chains_.size() * sizeof(MmltChain) + size_t(total_coords) * sizeof(PssCoord);

  program_ = s.Program("mmlt.cl", "-DSL_SOURCE_PSS");
  const size_t local = s.work_group_size;
  launches_.emplace(chains_.size(), local, st.pass_seconds);
  const cl_int num_chains = cl_int(chains_.size());
  {
    cl::Kernel k(program_, "mmlt_start");
    int a = s.dscene.SetArgs(k);
    k.setArg(a++, chain_buf_);
    k.setArg(a++, coords_);
    k.setArg(a++, cfg_.importance);
    k.setArg(a++, cl_uint(st.seed));
    k.setArg(a++, num_chains);
    RunKernel(s.dc, k, chains_.size(), local, "mmlt_start");
  }
  // Bootstrap and start, without the program builds (reported apart).
  bootstrap_seconds_ = Seconds(t_start) - (s.stats.program_seconds - program_before);
  ms.bootstrap_seconds += bootstrap_seconds_;

  // ---- 3. the mutation kernel ---------------------------------------------------------------
  length_scale_.assign(max_length + 1, 0.0f);
  length_mis_.assign(max_length + 1, 0.0f);
  used_.assign(max_length + 1, 0.0);
  UpdateNormalisation(false);
  scale_buf_ = ReadOnlyCopy(s.dc, length_scale_, "the MMLT normalisation");
  duty_buf_ = ReadOnlyCopy(s.dc, duty_, "the MMLT duty cycles");
  mis_buf_ = ReadOnlyCopy(s.dc, length_mis_, "the MMLT combination weights");
  mutate_ = cl::Kernel(program_, "mmlt_mutate");
  int a = s.dscene.SetArgs(mutate_);
  for (cl::Buffer* buf : {&chain_buf_, &coords_, &cfg_.importance, &scale_buf_, &duty_buf_, &mis_buf_,
                          &cfg_.splat_direct, &cfg_.splat_indirect,
                          cfg_.odd_splat_direct() ? &cfg_.odd_splat_direct : &cfg_.splat_direct,
                          cfg_.odd_splat_indirect() ? &cfg_.odd_splat_indirect : &cfg_.splat_indirect})
    mutate_.setArg(a++, *buf);
  mutate_.setArg(a++, num_chains);
  mutations_arg_ = a;
  mutate_.setArg(a++, cl_uint(0));  // mutations, set per launch
  mutate_.setArg(a++, cl_float(st.large_step));
  mutate_.setArg(a++, cl_float(st.small_step));
  for (int n = min_length; n <= max_length; ++n) effective_chains_ += double(ms.chains_per_length[n]) * duty_[n];
  if (design != KernelDesign::kMegakernel) {
    MmltChainBuffers wb{chain_buf_, coords_, cfg_.importance, scale_buf_, duty_buf_, mis_buf_,
                        cfg_.splat_direct, cfg_.splat_indirect,
                        cfg_.odd_splat_direct() ? cfg_.odd_splat_direct : cfg_.splat_direct,
                        cfg_.odd_splat_indirect() ? cfg_.odd_splat_indirect : cfg_.splat_indirect};
    wavefront_ = std::make_unique<MmltWavefront>(s, design, wb, chains_.size(), max_length);
  }
}

MmltChains::~MmltChains() = default;

// b_n, refined after every launch by the chains' large steps: each is an independent
// uniform sample of primary sample space, as a bootstrap path is, and there are far
// more of them (b's error scales a whole length's image, so it matters). A launch splats
// with the estimate made before it; at read-back each layer (direct: lengths 1-2,
// indirect: the rest) is scaled from the sum of the estimates its launches used to the
// latest one, so the image carries the best b there is (the lengths within a layer keep
// the weights their launches had). Under Kelemen's combination the weights are not
// proportional to b_n (b_n f / (f + p_L b_n)); the gain is then exact for the chains'
// share and approximate for the large steps', to the first order of b's relative change.
void MmltChains::UpdateNormalisation(bool read_chains) {
  RenderStats::Mmlt& ms = s_.stats.mmlt;
  if (read_chains)
    s_.dc.queue.enqueueReadBuffer(chain_buf_, CL_TRUE, 0, chains_.size() * sizeof(MmltChain), chains_.data());
  std::vector<LengthEstimate> all = est_;
  if (cfg_.refine_b)
    for (const MmltChain& ch : chains_) {
      LengthEstimate& e = all[ch.length];
      e.sum += ch.large_sum;
      e.sum2 += ch.large_sum2;
      e.count += ch.large_proposed;
    }
  double bsum = 0, var = 0;
  ms.b_samples = 0;
  ms.b_sum_per_length.assign(ms.b_per_length.size(), 0.0);
  ms.b_sum2_per_length.assign(ms.b_per_length.size(), 0.0);
  ms.b_count_per_length.assign(ms.b_per_length.size(), 0);
  for (int n = cfg_.min_length; n <= cfg_.max_length; ++n) {
    ms.b_sum_per_length[n] = all[n].sum;
    ms.b_sum2_per_length[n] = all[n].sum2;
    ms.b_count_per_length[n] = all[n].count;
    ms.b_per_length[n] = all[n].Mean();
    bsum += all[n].Mean();
    if (all[n].count > 0) var += all[n].Variance() / double(all[n].count);
    long cn = ms.chains_per_length[n];
    length_scale_[n] = cn > 0 ? float(all[n].Mean() / (double(cn) * double(duty_[n]))) : 0.0f;
    length_mis_[n] = cfg_.kelemen_mis ? float(s_.settings.large_step * all[n].Mean()) : 0.0f;
    ms.b_samples += all[n].count;
  }
  ms.b = bsum;
  ms.b_stderr = std::sqrt(var);
}

void MmltChains::Mutate(long count) {
  if (chains_.empty() || count <= 0) return;
  RenderStats::Mmlt& ms = s_.stats.mmlt;
  cl::CommandQueue& q = s_.dc.queue;
  mutate_.setArg(mutations_arg_, cl_uint(count));
  if (wavefront_)
    wavefront_->Mutate(count);
  else
    launches_->Run(s_.dc, mutate_, "mmlt_mutate", &s_.stats.launches, &s_.stats.longest_launch_seconds);
  try {
    for (int n = cfg_.min_length; n <= cfg_.max_length; ++n) used_[n] += ms.b_per_length[n] * double(count);
    mutations_per_chain_ += count;
    UpdateNormalisation(true);
    double want[2] = {0, 0}, got[2] = {0, 0};
    for (int n = cfg_.min_length; n <= cfg_.max_length; ++n) {
      int layer = n <= SL_DIRECT_MAX_LENGTH ? 0 : 1;
      want[layer] += ms.b_per_length[n] * double(mutations_per_chain_);
      got[layer] += used_[n];
    }
    for (int layer = 0; layer < 2; ++layer) gain_[layer] = got[layer] > 0 ? want[layer] / got[layer] : 1.0;
    q.enqueueWriteBuffer(scale_buf_, CL_TRUE, 0, length_scale_.size() * sizeof(float), length_scale_.data());
    q.enqueueWriteBuffer(mis_buf_, CL_TRUE, 0, length_mis_.size() * sizeof(float), length_mis_.data());
  } catch (const cl::Error& e) {
    throw ClFailure("updating the MMLT normalisation", e);
  }
}

void MmltChains::FinishStats() {
  RenderStats::Mmlt& ms = s_.stats.mmlt;
  if (std::getenv("SELMLT_DEBUG_MMLT"))
    for (int n = cfg_.min_length; n <= cfg_.max_length; ++n)
      std::fprintf(stderr, "length %d: b %.6g chains %ld bootstrap mean %.6g\n", n, ms.b_per_length[n],
                   ms.chains_per_length[n], est_[n].Mean());
  // The chains were read back after the last launch.
  double lp = 0, la = 0, sp = 0, sa = 0;
  for (const MmltChain& ch : chains_) {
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
