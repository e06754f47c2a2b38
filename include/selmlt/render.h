// Rendering a loaded scene: the settings every method shares, and what a render returns.
#pragma once

#include <selmlt/device_types.h>
#include <selmlt/image.h>
#include <selmlt/mask.h>
#include <selmlt/scene.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace selmlt {

// The random numbers of the OMC methods' paths (PT, LT, IBPT and the selective method's
// OMC part; kernels/sampling/): Owen-scrambled Sobol points per decision, or independent
// hashed numbers. MMLT's chains and bootstrap always use their own (source_pss.h).
enum class Sampler { kSobol, kHash };
const char* SamplerName(Sampler s);
// The kernel build option that selects it (kernels/sampling/sampling.h).
const char* SamplerDefine(Sampler s);

// The choices among the settings below, as enums: each has its name (what the CLI takes,
// the messages print and the image's metadata holds) and a parse function, which the CLI
// calls once per choice (src/render/choices.cpp). A parse function throws
// std::invalid_argument (one line, with the names there are) for any other name.

// The rendering methods (--method): path tracing, light tracing, IBPT, MMLT, MMLT's
// chains combined with their large steps by MIS (Kelemen et al. 2002), selective.
enum class Method { kPt, kLt, kIbpt, kMmlt, kMis, kSelective };
const char* MethodName(Method m);
Method ParseMethod(const std::string& name);
std::vector<std::string> MethodNames();  // every MethodName, in Method's order

// The selective method's OMC method (--omc; kAuto: pt or ibpt, by a trial), and the OMC
// method whose sample kernels a driver runs (src/render/session.h).
enum class OmcMethod { kIbpt, kLt, kPt, kAuto };
const char* OmcMethodName(OmcMethod m);
OmcMethod ParseOmcMethod(const std::string& name);

// The selective method's composite (--composite): eq. 3, or the selection of eq. 5-6.
enum class Composite { kBlend, kBinary };
const char* CompositeName(Composite c);
Composite ParseComposite(const std::string& name);

// The path lengths MMLT renders (--mmlt-light): every one, or three segments and longer.
enum class MmltLight { kAll, kIndirect };
const char* MmltLightName(MmltLight l);
MmltLight ParseMmltLight(const std::string& name);

// The scale of the selective method's MMLT image (--mmlt-normalisation): MMLT's own b, or
// the OMC image's totals (RenderSettings::mmlt_normalisation).
enum class MmltNormalisation { kBootstrap, kOmc };
const char* MmltNormalisationName(MmltNormalisation n);
MmltNormalisation ParseMmltNormalisation(const std::string& name);

struct RenderSettings {
  Method method = Method::kPt;
  Sampler sampler = Sampler::kSobol;
  long spp = 0;               // samples per pixel; 0 with time = 0 means 16
  double time_seconds = 0;    // wall-clock budget for the sampling passes; 0 = none
  int max_depth = 64;         // pbrt-v4 maxdepth: scattering events (1 = direct light only)
  int rr_depth = 2;           // Russian roulette from this many bounces on
  uint32_t seed = 0;
  std::string device;         // index or name ("" = SELMLT_DEVICE or the default)
  // Several devices in one process: "all" or a comma-separated list of indices or names
  // ("" = the one of `device`). Each renders its own film (src/scale/), merged at the end.
  std::string devices;
  bool progress = true;       // progress line on stderr
  double pass_seconds = 0.2;  // target length of one kernel launch (keeps GPU watchdogs away)
  // Counts per pass (samples per pixel; MMLT: mutations per chain), or 0 to size each pass
  // by its measured time to pass_seconds. MMLT's normalisation and the selective method's
  // interleaving follow the passes, so a fixed size makes a seed's image the same on every
  // run and machine (the tests' deterministic schedule); launches stay time-bounded.
  long pass_size = 0;
  const std::atomic<bool>* stop = nullptr;  // set (e.g. by SIGINT) to end after the current pass
  // Called at checkpoints with the film so far (for --checkpoint); may be empty.
  std::function<void(const struct RenderResult&)> checkpoint;
  double checkpoint_seconds = 0;

  // MMLT (--method mmlt). Budget: time_seconds, or mutations_per_pixel (default 16).
  double mutations_per_pixel = 0;
  // Chain population, spread over path lengths by their share of b; 0 = 1024 per compute
  // unit of the device (at least 1024).
  int chains = 0;
  double large_step = 0.3;        // probability of a large step
  double small_step = 1.0 / 64;   // largest small step in primary sample space (smallest: 1/16 of it)
  MmltLight mmlt_light = MmltLight::kAll;
  // Independent paths that estimate b and seed the chains; 0 = 100 per chain, at least
  // 100,000 (pbrt-v3's count).
  long bootstrap = 0;
  // Per-pixel importance alpha in (0, 1], row-major, width x height; empty = 1
  // everywhere. The MMLT target is luminance x alpha, so the image estimates alpha x I.
  std::vector<float> importance;

  // The selective method (--method selective, METHOD.md): an OMC method renders direct
  // light and the indirect light of the pixels its mask calls easy, MMLT the rest.
  // Budget: time_seconds (mask pass included), or spp OMC samples per pixel of the image
  // (default 64; when MMLT runs they come after the mask's, which are dropped) and
  // mutations_per_pixel of MMLT (default: as many as spp).
  // The OMC method: ibpt, lt, pt, or auto (a short trial of pt and ibpt before the mask;
  // the one with the lower relMSE per second renders: src/render/omc_choice.h; the choice
  // is timed, so the image of a seed is the same on every run only with a method named).
  OmcMethod omc = OmcMethod::kIbpt;
  long mask_spp = 16;                // OMC samples per pixel of the render the mask is built from
  MaskSettings mask;
  std::vector<MaskOverride> overrides;
  bool lambertian_omc = false;       // every Lambertian region to eps (the paper's heuristic for LT)
  Composite composite = Composite::kBlend;
  double mcmc_share = 0.5;           // share of the sampling time MMLT's passes get
  // Under time_seconds: balance the share by the measured variance of each part (starting
  // from mcmc_share); under sample budgets the two targets decide.
  bool mcmc_share_auto = false;
  // Under time_seconds, whether MMLT keeps the pixels the mask gave it: kMeasured, only
  // while it measures better than the OMC method alone there (a trial of the first
  // MMLT passes; src/render/selective.cpp, Selective::Gate); kMask, always. Under sample
  // budgets the mask decides (the counts asked for are kept).
  enum class MmltGate { kMeasured, kMask } mmlt_gate = MmltGate::kMeasured;
  // The scale of MMLT's image: kBootstrap (MMLT's own b) or kOmc (an experiment: per
  // mask class, from the OMC image's totals there; src/render/selective.cpp,
  // NormaliseByOmc: right means, but light MMLT missed in a class is spread over the rest).
  MmltNormalisation mmlt_normalisation = MmltNormalisation::kBootstrap;
  double mmlt_everywhere_share = 0.35;  // hard pixels above this share: alpha = 1 everywhere
};

struct RenderStats {
  long spp = 0;                // samples per pixel done
  double render_seconds = 0;   // sampling passes only
  double setup_seconds = 0;    // BVH, upload, program build
  bool program_from_cache = false;
  double program_seconds = 0;
  double paths_per_second = 0;
  bool interrupted = false;
  std::string device;          // device description
  size_t device_bytes = 0;     // device memory the render allocated (all its buffers, freed or not)
  // Sampling kernel launches and the longest of them: each is kept near
  // RenderSettings::pass_seconds (GPU display watchdogs reset a device after ~2 s).
  long launches = 0;
  double longest_launch_seconds = 0;
  int bvh_nodes = 0, bvh_depth = 0;  // inner nodes of the 4-wide BVH, its depth
  // Light tracing only: pixels whose first hit is a delta surface (mirror, smooth glass),
  // or that see the environment, which no light path can reach; they stay black
  // (G-buffer flags SL_GB_DELTA_CAMERA_VERTEX, SL_GB_MISS).
  long unreachable_pixels = 0;
  // Non-finite sums found in the film at read-back (written to the image as 0). The
  // kernels drop invalid contributions, so this is 0 unless something is wrong.
  size_t nonfinite_film_values = 0;

  // MMLT only.
  struct Mmlt {
    // The normalisation b (mean target over primary sample space): from the bootstrap
    // alone, and refined by the chains' large steps (what the image is scaled by).
    double bootstrap_b = 0, bootstrap_b_stderr = 0;
    double b = 0, b_stderr = 0;
    long b_samples = 0;
    std::vector<double> b_per_length;  // index = path segments (0 unused)
    // The estimates behind b_per_length, to pool several devices' (src/scale/merge.h).
    std::vector<double> b_sum_per_length, b_sum2_per_length;
    std::vector<long> b_count_per_length;
    std::vector<long> chains_per_length;
    long chains = 0;
    long bootstrap_paths = 0;
    double bootstrap_seconds = 0;
    long mutations_per_chain = 0;
    double mutations_per_pixel = 0, mutations_per_second = 0;
    double large_acceptance = 0, small_acceptance = 0;
    long max_rejection_run = 0;    // longest run of rejections of any chain: a stuck-chain signal
    size_t nonfinite_chain_values = 0;  // chains whose state is not finite and >= 0 (a bug if not 0)
    size_t device_bytes = 0;       // chains and their coordinates
  } mmlt;

  // Selective only.
  struct Selective {
    std::string decision;      // "selective", "omc" (no hard pixel), "mmlt everywhere"
    double hard_share = 0;     // share of pixels the mask gives alpha = 1
    long omc_spp = 0;          // OMC samples per pixel in the image (the mask's only when MMLT did not run)
    double mask_seconds = 0;   // building the mask on the host (after its OMC passes)
    double omc_seconds = 0, mcmc_seconds = 0;  // sampling time of each
    double mcmc_share = 0;     // MMLT's share of the time at the end (--mcmc-share auto moves it)
    // The OMC method that rendered (what --omc auto chose), by OmcMethodName; empty until
    // chosen (a checkpoint during --omc auto's trial).
    std::string omc;
    std::vector<double> omc_costs;  // --omc auto: relMSE x seconds of pt, ibpt in the trial
    // --omc auto chose pt and no MMLT runs: the weight of ibpt's trial renders in the image
    // (0: none merged).
    double trial_merge_weight = 0;
    // --mmlt-gate measured: "kept" or "dropped" ("" when no trial ran), and the predicted
    // relMSE-weighted error sums at the end of the budget with MMLT and without it.
    std::string mmlt_trial;
    double trial_with_mmlt = 0, trial_without_mmlt = 0;
  } selective;

  // The job: every device of every process (src/scale/). Counts and rates above are the
  // job's; `device` lists the devices.
  struct Job {
    int members = 1, ranks = 1;
    std::vector<std::string> devices;   // that rendered, each "rank r (host): device" under MPI
    std::vector<double> work_shares;    // each one's share of the samples (or mutations)
    std::vector<std::string> failures;  // "device NAME: what went wrong", of this process
    bool writes_outputs = true;         // this process holds the job's leader
    // The last merge of the members' films (at a checkpoint or the end): what one member
    // sent and how long it took (the exchange with the others included).
    size_t merge_bytes = 0;
    double merge_seconds = 0;
    // The exchanges before each pass (passes in step): how many, and the time spent in
    // them, waiting for the slowest member included (the longest of any member).
    long exchanges = 0;
    double exchange_seconds = 0;
  } job;
};

struct RenderResult {
  Image direct;    // radiance per pixel, direct light (emitter seen, or eye -> surface -> light)
  Image indirect;  // every longer path
  std::vector<GBufferTexel> gbuffer;  // first hit through each pixel centre
  RenderStats stats;
  // Selective only: the two terms whose sum is `indirect` (blend: I_omc (1 - alpha) and
  // I_mmlt; binary: each where it is selected), and the mask with its stages.
  Image indirect_omc, indirect_mcmc;
  Mask mask;
  Image Combined() const;  // direct + indirect
};

// Renders `scene` (which it may reorder into BVH order). Throws DeviceError on device
// failures and std::invalid_argument on bad settings.
RenderResult Render(Scene& scene, const RenderSettings& settings);

}  // namespace selmlt
