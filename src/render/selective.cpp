// The selective method (METHOD.md, Algorithm 1): an OMC method (IBPT, LT or PT) renders
// direct light everywhere and indirect light where it is good; MMLT, with the importance
// alpha in its target, renders indirect light where the OMC method leaves impulse noise.
//
//  1. Mask: `mask_spp` OMC samples per pixel in two independent parts, direct and
//     indirect apart; the importance alpha from the indirect image's relative variance
//     per G-buffer region (or the paper's impulse noise; src/mask/). When MMLT runs, the
//     OMC film then starts again: alpha was chosen from those samples, so weighting them
//     by (1 - alpha) would be biased. When it does not, they are the image's first.
//     Under --omc auto the chosen method's two trial renders are those parts (no mask
//     passes follow), kept on the host and merged into the image by their counts; where
//     PT is chosen, IBPT's two join it too, by their measured variance (LoserTrialWeight).
//  2. Decide: no hard pixel -> the OMC method renders everything (no MMLT program is
//     built); more hard pixels than `mmlt_everywhere_share` -> alpha = 1 everywhere
//     (METHOD.md section 7: beyond 30-40 % MMLT on the whole image is better).
//  3. Loop: OMC passes and MMLT passes (`--mmlt-light indirect`, importance alpha), the
//     time split by `mcmc_share`, or under `mcmc_share_auto` by the measured variance of
//     each part (BestMcmcShare), until the budget is spent. Under a time budget the
//     first MMLT passes are a trial (Gate): where MMLT's measured error per second would
//     not lower the image's, it stops, and the OMC method renders everything, its mask
//     samples included.
//  4. Composite: direct = D_omc (+ MMLT's direct light where the OMC method cannot make
//     it), indirect = I_omc (1 - alpha) + I_mmlt (eq. 3), or the binary selection.
//
// The OMC weight (1 - alpha) is applied when the film is read back, not per sample: the
// OMC film keeps I_omc apart, and a weight that is constant per pixel gives the same
// number either way (the light strategy's splats are weighted by the pixel they land in,
// which is the pixel the weight belongs to). It costs nothing in the kernels and keeps
// I_omc itself, which the binary composite needs (I_omc / (1 - eps) = I_omc there).
//
// With LT as the OMC method, pixels whose camera vertex is a delta surface (or that see
// the environment) get no light at all from it, direct or indirect: the mask gives them
// alpha = 1, and MMLT renders their direct light too, through a second importance plane
// that is 1 on those pixels and 0 elsewhere (so the chains of one and two segments go
// only there).
#include "render/mmlt_chains.h"
#include "render/mmlt_trial.h"
#include "render/omc_choice.h"
#include "scale/balance.h"
#include "scale/merge.h"

#include <selmlt/mask.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <optional>
#include <stdexcept>

namespace selmlt {

namespace {

// Under --time MMLT's bootstrap runs for this share of MMLT's time. More than --method
// mmlt's 5 %: here b stays the bootstrap's (MmltConfig::refine_b), and its error scales
// the hard pixels' image (on the water pool, 260,000 paths gave b to 40 %).
constexpr double kBootstrapShare = 0.2;
// Without a time budget: OMC samples per pixel, as the other methods (the mask's are the
// image's first when MMLT does not run).
constexpr long kDefaultSpp = 16;
// --mmlt-gate measured: the trial ends once MMLT has sampled this share of the budget
// (after its bootstrap) and the OMC film has two parts to compare; a longer trial measures
// better and costs more where MMLT is dropped.
constexpr double kTrialShare = 0.05;
// The trial's chains start from this share of the bootstrap (of its default size and
// time): where MMLT is dropped the bootstrap was most of the trial's cost (bathroom, 2.5 s
// of 3.2); where it is kept, MMLT starts again from a whole one.
constexpr double kTrialBootstrap = 0.25;

// "Lambertian" for --lambertian-omc: no metal, no transmission, no clear coat, and a
// specular lobe so wide (roughness >= 0.9; the project's scenes write 1 for diffuse
// surfaces) that light tracing renders the surface as well as a diffuse one.
bool IsLambertian(const Material& m) {
  return m.metallic == 0.0f && m.transmission == 0.0f && m.clearcoat == 0.0f && m.roughness >= 0.9f &&
         !(m.flags & SL_MAT_VOLUME);
}

void Validate(const RenderSettings& st) {
  if (!(st.mcmc_share > 0 && st.mcmc_share < 1)) throw std::invalid_argument("--mcmc-share must be in (0, 1) or auto");
  if (st.mask_spp < 1) throw std::invalid_argument("--mask-spp must be at least 1");
  if (st.mask.rule == MaskRule::kVariance && st.mask_spp < 2)
    throw std::invalid_argument("--mask-spp must be at least 2 with --mask variance (two independent parts)");
  if (!(st.mmlt_everywhere_share > 0 && st.mmlt_everywhere_share <= 1))
    throw std::invalid_argument("the share of hard pixels for MMLT everywhere must be in (0, 1]");
  if (st.time_seconds <= 0 && st.spp > 0 && st.spp < st.mask_spp)
    throw std::invalid_argument("--spp (" + std::to_string(st.spp) + ") must be at least --mask-spp (" +
                                std::to_string(st.mask_spp) + ")");
  ValidateMmltSettings(st);
}

// The names overrides match: every object's node and mesh name, every material's.
struct SceneNames {
  std::vector<std::string> objects, meshes;
  explicit SceneNames(const Scene& scene) {
    for (const ObjectInfo& o : scene.objects) {
      objects.push_back(o.name);
      meshes.push_back(o.mesh);
    }
  }
};

// The selective render's state between passes, and the composite it reads back.
class Selective {
 public:
  explicit Selective(RenderSession& s)
      : s_(s), st_(s.settings), pixels_(size_t(s.film->width) * s.film->height),
        progress_(s.settings.progress && (!s.team.Shared() || s.team.Leader())) {}

  RenderResult Run() {
    Validate(st_);
    // An override that names nothing is refused before any sampling.
    const SceneNames names(s_.scene);
    CheckOverrides(st_.overrides, names.objects, names.meshes, s_.scene.material_names);
    auto t0 = std::chrono::steady_clock::now();
    program_seconds_at_start_ = s_.stats.program_seconds;
    RenderStats::Selective& ss = s_.stats.selective;
    const bool timed = st_.time_seconds > 0;
    omc_method_ = st_.omc == OmcMethod::kAuto ? ChooseOmc() : st_.omc;
    ss.omc = OmcMethodName(omc_method_);  // stopped during the trial: the mask's first pass sees it too
    omc_ = std::make_unique<SamplePasses>(OmcSamplePasses(s_, omc_method_));

    // ---- 1. the mask --------------------------------------------------------------------
    // In two independent parts: their difference measures the OMC image's variance per
    // pixel, which the variance mask and the automatic time split need.
    Image half_direct, half_indirect, mask_direct, mask_indirect;
    if (chosen_trial_) {
      // --omc auto: the chosen method's trial renders, under seeds of their own.
      const TrialRenders& t = *chosen_trial_;
      mask_direct = MeanOfTwo(t.direct[0], t.direct[1]);
      mask_indirect = MeanOfTwo(t.indirect[0], t.indirect[1]);
      half_direct = t.direct[0];
      half_indirect = t.indirect[0];
      local_half_ = t.spp;
      mask_samples_ = 2 * t.spp;
      omc_seconds_ += t.seconds;
      chosen_trial_.reset();
    } else {
      // The film's first samples, read back between the halves.
      const long first_half = std::max<long>(1, st_.mask_spp / 2);
      for (long target : {first_half, st_.mask_spp}) {
        if (target <= s_.spp_done) continue;
        PassPlan plan;
        plan.target = target;
        plan.work_per_count = double(pixels_);
        const std::string label = std::string("mask (") + OmcMethodName(omc_method_) + ")";
        PassLoop loop(s_, label.c_str(), plan);
        loop.Run([&](long first, long count) { omc_->Run(first, count); });
        omc_seconds_ += s_.stats.render_seconds;
        if (s_.stats.interrupted) return Compose();
        if (target == first_half) {
          s_.film->ReadRadiance(&half_direct, &half_indirect, double(s_.spp_done));
          local_half_ = s_.spp_done;
        }
      }
      s_.film->ReadRadiance(&mask_direct, &mask_indirect, double(s_.spp_done));
      mask_samples_ = s_.spp_done;
      mask_in_film_ = true;
    }
    auto t_mask = std::chrono::steady_clock::now();
    gbuffer_ = s_.film->ReadGBuffer();
    MaskSamples samples{mask_indirect, half_indirect, mask_samples_, local_half_};
    Image mask_direct_job;  // a job of several: the merged direct image
    if (s_.team.Shared()) {
      // One mask for the whole job: built by the leader from every device's mask samples,
      // then sent to all, so that every device's chains have the same importance. Each
      // part is merged by its own counts; the job's parts stay independent.
      std::vector<double> counts = {double(s_.spp_done), double(local_half_)};
      s_.team.SumAll(counts);
      Image merged_direct = mask_direct, merged_half_direct = half_direct;
      MergeImages(s_.team, double(s_.spp_done), {&merged_direct, &samples.indirect});
      MergeImages(s_.team, double(local_half_), {&merged_half_direct, &samples.first});
      mask_direct_job = merged_direct;
      samples.spp = long(counts[0]);
      samples.first_spp = long(counts[1]);
      if (s_.team.Leader()) BuildTheMask(samples);
      BroadcastMask();
    } else {
      BuildTheMask(samples);
    }
    ss.mask_seconds = Seconds(t_mask);
    {
      const Image& d = s_.team.Shared() ? mask_direct_job : mask_direct;
      rel_weight_.resize(pixels_);
      for (size_t p = 0; p < pixels_; ++p) {
        const double l = Lum(d, p) + Lum(samples.indirect, p);
        rel_weight_[p] = float(1.0 / (l * l + kRelMseEpsilon));  // relMSE's weight
      }
    }

    // ---- 2. decide ------------------------------------------------------------------------
    ss.hard_share = mask_.hard_share;
    const double pct = 100.0 * mask_.hard_share;
    if (mask_.hard_share <= 0) {
      ss.decision = "omc";
      omc_weight_.assign(pixels_, 1.0f);
      if (Speaks())
        std::fprintf(stderr, "selective: no hard pixel in the mask (%ld spp of %s): %s renders the whole image, MMLT is not run\n",
                     mask_samples_, OmcMethodName(omc_method_), OmcMethodName(omc_method_));
    } else {
      const double program_before_mmlt = s_.stats.program_seconds;
      if (mask_.hard_share > st_.mmlt_everywhere_share) {
        ss.decision = "mmlt everywhere";
        std::fill(mask_.alpha.begin(), mask_.alpha.end(), 1.0f);
        if (Speaks())
          std::fprintf(stderr,
                       "selective: %.1f%% of pixels are hard (above %.0f%%): MMLT renders the indirect light of the "
                       "whole image, %s the direct light\n",
                       pct, 100.0 * st_.mmlt_everywhere_share, OmcMethodName(omc_method_));
      } else {
        ss.decision = "selective";
        if (Speaks())
          std::fprintf(stderr, "selective: %.1f%% of pixels are hard (at most %.0f%%): MMLT renders their indirect light, %s the rest\n",
                       pct, 100.0 * st_.mmlt_everywhere_share, OmcMethodName(omc_method_));
      }
      omc_weight_.resize(pixels_);
      for (size_t p = 0; p < pixels_; ++p) omc_weight_[p] = 1.0f - mask_.alpha[p];
      const double sampled = Seconds(t0) - (s_.stats.program_seconds - program_seconds_at_start_);
      StartMmlt(timed ? std::max(0.0, st_.time_seconds - sampled) : 0, TrialRuns() ? kTrialBootstrap : 1.0);
      mcmc_seconds_ -= s_.stats.program_seconds - program_before_mmlt;
      if (!chains_) {
        // MMLT could not start (StartMmlt said why): the OMC method keeps all the indirect
        // light, or the composite would lose alpha x I where alpha = 1.
        ss.decision = "omc";
        omc_weight_.assign(pixels_, 1.0f);
      }
    }

    if (chains_) {
      // The mask's samples chose alpha, so under the weight (1 - alpha) they would be a
      // biased sample (a region is judged easy when its samples happened to be quiet): the
      // OMC film starts again, its sample indices going on after the mask's.
      if (mask_in_film_) {
        s_.film->Clear();
        sample_base_ = s_.spp_done;
        s_.spp_done = 0;
        mask_in_film_ = false;
      }
      // Kept for a trial that drops MMLT: then alpha weighs nothing, and they count again.
      if (TrialRuns()) {
        gate_pending_ = true;
        mask_direct_ = std::move(mask_direct);
        mask_indirect_ = std::move(mask_indirect);
      }
    } else if (!mask_in_film_) {
      // No MMLT, and the mask's samples are the trial's: the image's, beside the film's.
      mask_direct_ = std::move(mask_direct);
      mask_indirect_ = std::move(mask_indirect);
      mask_samples_back_ = true;
    }

    // ---- 3. the loop ----------------------------------------------------------------------
    if (s_.team.Shared())
      LoopShared(t0);
    else
      Loop(t0);
    s_.stats.render_seconds = Seconds(t0) - (s_.stats.program_seconds - program_seconds_at_start_);
    ss.omc_seconds = omc_seconds_;
    ss.mcmc_seconds = mcmc_seconds_;
    ss.mcmc_share = share_;
    if (chains_) chains_->FinishStats();
    return Compose();
  }

 private:
  // Whether this member prints what the job decides (the leader of a job of several).
  bool Speaks() const { return !s_.team.Shared() || s_.team.Leader(); }

  // The leader's mask to every member: its planes, region count and hard share.
  void BroadcastMask() {
    std::vector<float> v;
    if (s_.team.Leader()) {
      v = {float(mask_.region_count), float(mask_.hard_share)};
      v.insert(v.end(), mask_.alpha.begin(), mask_.alpha.end());
      v.insert(v.end(), mask_.noise.begin(), mask_.noise.end());
      v.insert(v.end(), mask_.aggregated.begin(), mask_.aggregated.end());
      for (int r : mask_.regions) v.push_back(float(r));  // region ids < 2^24: exact
    }
    s_.team.Broadcast(v);
    if (v.size() != 2 + 4 * pixels_) throw std::logic_error("the broadcast mask has the wrong size");
    if (!s_.team.Leader()) {
      mask_.region_count = int(v[0]);
      mask_.hard_share = double(v[1]);
      auto plane = [&](int k) { return std::vector<float>(v.begin() + long(2 + k * pixels_), v.begin() + long(2 + (k + 1) * pixels_)); };
      mask_.alpha = plane(0);
      mask_.noise = plane(1);
      mask_.aggregated = plane(2);
      std::vector<float> regions = plane(3);
      mask_.regions.assign(regions.begin(), regions.end());
    }
    // hard_share went through a float: the leader's double is what every member must use.
    std::vector<double> hs = {s_.team.Leader() ? mask_.hard_share : 0.0};
    s_.team.SumAll(hs);
    mask_.hard_share = hs[0];
  }

  void BuildTheMask(const MaskSamples& i) {
    const Scene& sc = s_.scene;
    const SceneNames names(sc);
    std::vector<int> lambertian;
    if (st_.lambertian_omc)
      for (size_t m = 0; m < sc.materials.size(); ++m)
        if (IsLambertian(sc.materials[m])) lambertian.push_back(int(m));
    mask_ = BuildMask(i, gbuffer_, st_.mask, st_.overrides, names.objects, names.meshes, sc.material_names, UnreachableFlags(),
                      lambertian);
    if (std::getenv("SELMLT_DEBUG_MASK")) PrintRegions(i);
  }

  // SELMLT_DEBUG_MASK: every region of 16 pixels or more, with what the rule measured.
  void PrintRegions(const MaskSamples& i) const {
    std::vector<long> n(size_t(mask_.region_count), 0);
    std::vector<double> lum(n.size(), 0.0);
    std::vector<size_t> first(n.size(), 0), peak(n.size(), 0);
    for (size_t p = 0; p < pixels_; ++p) {
      const size_t r = size_t(mask_.regions[p]);
      if (n[r]++ == 0) first[r] = peak[r] = p;
      lum[r] += Lum(i.indirect, p);
      if (mask_.noise[p] > mask_.noise[peak[r]]) peak[r] = p;
    }
    const Scene& sc = s_.scene;
    for (size_t r = 0; r < n.size(); ++r) {
      if (n[r] < 16) continue;
      const GBufferTexel& g = gbuffer_[first[r]];
      const std::string obj = g.object >= 0 && size_t(g.object) < sc.objects.size() ? sc.objects[size_t(g.object)].name : "-";
      const std::string mat = g.material >= 0 && size_t(g.material) < sc.material_names.size() ? sc.material_names[size_t(g.material)] : "-";
      const int w = s_.film->width;
      std::fprintf(stderr,
                   "mask region %zu: %ld px, object %s, material %s, indirect mean %.4g, value %.4g, alpha %g, noisiest "
                   "pixel (%zu, %zu) %.3g of it\n",
                   r, n[r], obj.c_str(), mat.c_str(), lum[r] / double(n[r]), double(mask_.aggregated[first[r]]),
                   double(mask_.alpha[first[r]]), peak[r] % size_t(w), peak[r] / size_t(w),
                   double(mask_.noise[peak[r]]) / std::max(1e-30, double(n[r]) * double(mask_.aggregated[first[r]])));
    }
  }

  // --omc auto: a trial of PT and of IBPT (omc_choice.h), each two renders of half the
  // mask's samples per pixel under seeds of their own (independent of the image's),
  // and the one whose relMSE per second (under sample budgets: per unit of work), carried
  // to the samples the budget buys it (CostToTheEnd), is lower renders the OMC part; its
  // two renders are the mask's samples (chosen_trial_), so the trial costs the other
  // method's renders only (1.6x PT's time at --spp 64: bench/RESULTS.md). They chose the
  // method, as the mask's samples chose "no hard pixel" before: where a firefly decides
  // the choice, the renders kept are the ones without it, a selection weighing 2k / N of
  // the image (all of it at the default 16 spp), consistent as N grows. A job of several devices keeps IBPT (the
  // trial would need the members' films merged).
  OmcMethod ChooseOmc() {
    if (s_.team.Shared()) return OmcMethod::kIbpt;
    const long k = std::max<long>(1, st_.mask_spp / 2);
    std::vector<OmcTrial> trials;
    std::vector<TrialRenders> renders;
    for (OmcMethod method : {OmcMethod::kPt, OmcMethod::kIbpt}) {
      SamplePasses passes = OmcSamplePasses(s_, method);
      OmcTrial t;
      t.method = method;
      t.spp = k;
      TrialRenders r;
      r.spp = k;
      // The clock under --time: the fastest pass's seconds per sample, as the image's
      // long passes run. A trial's short passes carry launch overheads that weigh more for
      // the cheaper method (7 % of PT's samples at 256x256, 2 % of IBPT's).
      double per_sample = std::numeric_limits<double>::infinity();
      for (Image* out : {&t.a, &t.b}) {
        const int part = out == &t.a ? 0 : 1;
        passes.SetSeed(st_.seed ^ kTrialSeedMix[part]);
        const std::string label = std::string("choosing the OMC method (") + OmcMethodName(method) + ")";
        s_.spp_done = 0;
        // Read back at k / 2 too: how its figure falls with samples (ConvergenceSlope).
        for (long target : {k / 2, k}) {
          if (target <= s_.spp_done) continue;
          PassPlan plan;
          plan.target = target;
          plan.work_per_count = double(pixels_);
          PassLoop loop(s_, label.c_str(), plan);
          loop.Run([&](long first, long count) {
            const auto t0 = std::chrono::steady_clock::now();
            passes.Run(first, count);
            per_sample = std::min(per_sample, Seconds(t0) / double(count));
          });
          r.seconds += s_.stats.render_seconds;
          if (target == k / 2 && !s_.stats.interrupted) (part == 0 ? t.a_half : t.b_half) = ReadCombined(target);
        }
        s_.film->ReadRadiance(&r.direct[part], &r.indirect[part], double(k));
        *out = r.direct[part];
        for (size_t i = 0; i < out->data.size(); ++i) out->data[i] += r.indirect[part].data[i];
        // The light strategy's part apart (omc_choice.h).
        if (part == 0 && method == OmcMethod::kIbpt) t.a_light = ReadCombined(k, FilmPart::kSplat);
        s_.film->Clear();
        if (s_.stats.interrupted) break;
      }
      // Under sample budgets the trial's clock is work (mmlt_trial.h), so that a seed
      // chooses the same in every run; not in omc_seconds_: the loop's rates are the image's.
      t.seconds = double(2 * k) * (Timed() ? per_sample : OmcSampleCost(method));
      t.end_spp = Timed() ? st_.time_seconds / per_sample : double(SppTarget());
      trials.push_back(std::move(t));
      renders.push_back(std::move(r));
      if (s_.stats.interrupted) break;
    }
    s_.spp_done = 0;
    if (s_.stats.interrupted) return OmcMethod::kIbpt;
    std::vector<double> costs, slopes;
    const size_t best = CheaperTrial(trials, &costs, &slopes);
    const OmcMethod chosen = trials[best].method;
    const double end_spp[2] = {trials[0].end_spp, trials[1].end_spp};
    // PT's win leaves IBPT's renders, which see every light PT does (not the other way
    // round: PT misses what only light sub-paths carry): they join the image (Compose).
    if (trials[best].method == OmcMethod::kPt && std::isfinite(costs[1 - best])) {
      LoserTrial l;
      l.normaliser = TrialMedian(trials);
      l.slope = slopes[best];
      l.direct = MeanOfTwo(renders[1 - best].direct[0], renders[1 - best].direct[1]);
      l.indirect = MeanOfTwo(renders[1 - best].indirect[0], renders[1 - best].indirect[1]);
      l.winner = std::move(trials[best]);
      l.loser = std::move(trials[1 - best]);
      loser_trial_ = std::move(l);
    }
    chosen_trial_ = std::move(renders[best]);
    if (Speaks() && std::isinf(costs[0]))
      std::fprintf(stderr, "selective: --omc auto: pt misses light that ibpt's light sub-paths carry (%ld spp twice each): ibpt\n", k);
    else if (Speaks())
      std::fprintf(stderr,
                   "selective: --omc auto: relMSE x %s of pt %.3g, ibpt %.3g (%ld spp twice each; their figures "
                   "x %.3f, %.3f per doubling of samples, to %.0f, %.0f spp): %s\n",
                   Timed() ? "seconds" : "work", costs[0], costs[1], k, slopes[0], slopes[1], end_spp[0], end_spp[1],
                   OmcMethodName(chosen));
    s_.stats.selective.omc_costs = costs;
    return chosen;
  }

  // G-buffer flags of the pixels the OMC method cannot render at all.
  int UnreachableFlags() const {
    if (omc_method_ != OmcMethod::kLt) return 0;
    return SL_GB_DELTA_CAMERA_VERTEX | (s_.scene.globals.env_light >= 0 ? SL_GB_MISS : 0);
  }

  // --mmlt-gate measured: MMLT's first passes are a trial (a job of several devices
  // has none: its members' films would have to be merged for every measurement).
  bool TrialRuns() const { return st_.mmlt_gate == RenderSettings::MmltGate::kMeasured && !s_.team.Shared(); }

  // `bootstrap_fraction` of a default-size bootstrap (MmltConfig), of its time under --time.
  void StartMmlt(double time_left, double bootstrap_fraction) {
    std::vector<float> direct(pixels_, 0.0f);
    bool any_direct = false;
    if (const int flags = UnreachableFlags())
      for (size_t p = 0; p < pixels_; ++p)
        if (gbuffer_[p].flags & flags) direct[p] = 1.0f, any_direct = true;
    MmltConfig cfg;
    cfg.min_length = any_direct ? 1 : SL_DIRECT_MAX_LENGTH + 1;
    cfg.max_length = st_.max_depth + 1;
    if (cfg.min_length > cfg.max_length) {
      std::fprintf(stderr, "selective: no path of three segments or more within --max-depth %d: MMLT is not run\n",
                   st_.max_depth);
      return;
    }
    auto t = std::chrono::steady_clock::now();
    // Two half-images, chains of even and of odd index (their difference measures the
    // MMLT image's variance, for the automatic time split).
    for (auto* f : {&mcmc_film_, &mcmc_film_odd_}) {
      *f = std::make_unique<DeviceFilm>(s_.dc, s_.film->width, s_.film->height, FilmLayers{false, true, false});
    }
    cfg.importance = UploadImportance(s_, mask_.alpha, direct);
    cfg.splat_direct = mcmc_film_->splat_direct;
    cfg.splat_indirect = mcmc_film_->splat_indirect;
    cfg.odd_splat_direct = mcmc_film_odd_->splat_direct;
    cfg.odd_splat_indirect = mcmc_film_odd_->splat_indirect;
    cfg.chains = st_.chains;
    cfg.bootstrap = st_.bootstrap;
    cfg.bootstrap_seconds = time_left > 0 ? kBootstrapShare * st_.mcmc_share * time_left * bootstrap_fraction : 0;
    cfg.bootstrap_max_seconds = cfg.bootstrap_seconds;
    cfg.bootstrap_fraction = bootstrap_fraction;
    small_bootstrap_ = bootstrap_fraction < 1 && st_.bootstrap <= 0;
    if (st_.time_seconds <= 0)
      cfg.expected_mutations = long(std::min(1e15, (st_.mutations_per_pixel > 0 ? st_.mutations_per_pixel
                                                                                 : double(SppTarget())) * double(pixels_)));
    // The chains' share of each region must stay the bootstrap's (mmlt_chains.h).
    cfg.refine_b = false;
    chains_ = std::make_unique<MmltChains>(s_, cfg);
    mcmc_seconds_ += Seconds(t);
    // In a job of several devices MMLT runs if any device's bootstrap found light; one
    // whose did not keeps its (empty) chains and takes part with no MMLT work.
    std::vector<double> any = {chains_->Empty() ? 0.0 : 1.0};
    s_.team.SumAll(any);
    if (any[0] == 0) {
      if (Speaks()) std::fprintf(stderr, "selective: no bootstrap path carries light to the hard pixels: MMLT is not run\n");
      chains_.reset();
      return;
    }
    if (chains_->Empty()) return;
    if (st_.time_seconds <= 0) {
      double mpp = st_.mutations_per_pixel > 0 ? st_.mutations_per_pixel : double(SppTarget());
      mcmc_target_ = std::max<long>(1, std::lround(std::ceil(mpp * double(pixels_) / chains_->EffectiveChains())));
    }
  }

  // The two MMLT half-images (chains of even and odd index), each normalised as a share
  // of the whole: their sum is MMLT's image. Returns the non-finite values found.
  size_t ReadMcmc(Image* even_direct, Image* even_indirect, Image* odd_direct, Image* odd_indirect) const {
    // The splat film over mutations per chain / pixels is the image (mmlt_chains.h).
    const double divisor = double(chains_->MutationsPerChain()) / double(pixels_);
    if (divisor <= 0) {  // no mutation yet (or this device has no chains): black
      for (Image* im : {even_direct, even_indirect, odd_direct, odd_indirect}) *im = Image(s_.film->width, s_.film->height, 3);
      return 0;
    }
    size_t bad = mcmc_film_->ReadRadiance(even_direct, even_indirect, divisor) +
                 mcmc_film_odd_->ReadRadiance(odd_direct, odd_indirect, divisor);
    for (Image* im : {even_direct, odd_direct})
      for (float& v : im->data) v = float(double(v) * chains_->Gain(0));
    for (Image* im : {even_indirect, odd_indirect})
      for (float& v : im->data) v = float(double(v) * chains_->Gain(1));
    return bad;
  }

  static double Lum(const Image& im, size_t p) {
    return RgbLuminance(&im.data[p * 3]);
  }

  // The film's direct + indirect (of `part`) after `spp` samples per pixel.
  Image ReadCombined(long spp, FilmPart part = FilmPart::kAll) const {
    Image direct, indirect;
    s_.film->ReadRadiance(&direct, &indirect, double(spp), part);
    for (size_t i = 0; i < direct.data.size(); ++i) direct.data[i] += indirect.data[i];
    return direct;
  }

  static Image MeanOfTwo(const Image& x, const Image& y) {
    Image m = x;
    for (size_t i = 0; i < m.data.size(); ++i) m.data[i] = 0.5f * (x.data[i] + y.data[i]);
    return m;
  }

  // What the automatic split and the trial weigh, each a sum over pixels weighted as
  // relMSE weighs them (rel_weight_): the OMC part's variance x seconds with MMLT
  // (D + (1 - alpha) I) and without it (D + I), from the film's two independent parts
  // before and after the snapshot, E (m1 - m2)^2 = sigma^2 (1/k1 + 1/k2); and MMLT's error
  // now, from its two half-images (chains of even and odd index), for which E (e - o)^2 =
  // Var(e + o) if they were independent. They are not quite: they share the bootstrap
  // (its b and the pool their starts are drawn from, neighbouring chains often from one
  // path). What both share (light the whole bootstrap missed: on the water pool MMLT's
  // pool floor held 1 % of its light) only the OMC image can show: E (M - alpha O)^2 is
  // MMLT's whole error plus the OMC mean's variance, and what it holds beyond those and
  // the halves' is counted as MMLT's bias, an error that time does not reduce.
  // Empty until each part has something to compare.
  std::optional<TrialMeasurement> Measure() const {
    if (!chains_ || chains_->MutationsPerChain() == 0 || snap_spp_ <= 0 || s_.spp_done <= snap_spp_) return {};
    const double t_mcmc = McmcClock(), t_omc = OmcClock();
    if (t_mcmc <= 0 || t_omc <= 0) return {};
    Image d, i, ed, ei, od, oi;
    s_.film->ReadRadiance(&d, &i, double(s_.spp_done));
    ReadMcmc(&ed, &ei, &od, &oi);
    // The trial judges MMLT's image as the composite will hold it.
    if (st_.mmlt_normalisation == MmltNormalisation::kOmc) NormaliseHalvesByOmc(i, &ei, &oi);
    const double n = double(s_.spp_done), k1 = double(snap_spp_), k2 = n - k1;
    TrialMeasurement m;
    m.t_mcmc = t_mcmc;
    double cross = 0, omc_variance_now = 0, total_mcmc = 0, total_omc = 0, variance_omc = 0, halves = 0;
    for (size_t p = 0; p < pixels_; ++p) {
      const double w = rel_weight_[p];
      double omc[2];
      for (int with = 0; with < 2; ++with) {
        const double wi = with ? omc_weight_[p] : 1.0;
        const double m1 = Lum(snap_direct_, p) + wi * Lum(snap_indirect_, p);
        const double m2 = (n * (Lum(d, p) + wi * Lum(i, p)) - k1 * m1) / k2;
        omc[with] = (m1 - m2) * (m1 - m2) / (1.0 / k1 + 1.0 / k2);
      }
      const double diff = Lum(ed, p) + Lum(ei, p) - Lum(od, p) - Lum(oi, p);
      // The indirect light alone: the OMC mean's variance now, and MMLT's image against it.
      const double a = mask_.alpha[p];
      const double i1 = Lum(snap_indirect_, p), i2 = (n * Lum(i, p) - k1 * i1) / k2;
      const double omc_now = a * a * (i1 - i2) * (i1 - i2) / (1.0 / k1 + 1.0 / k2) / n;
      const double apart = Lum(ei, p) + Lum(oi, p) - a * Lum(i, p);
      if (!std::isfinite(omc[0] + omc[1] + diff + omc_now + apart)) continue;
      m.omc_without += w * omc[0];
      m.omc_with += w * omc[1];
      m.mcmc += w * diff * diff;
      cross += w * apart * apart;
      omc_variance_now += w * omc_now;
      total_mcmc += Lum(ei, p) + Lum(oi, p);
      total_omc += a * Lum(i, p);
      variance_omc += omc_now;
      halves += Lum(ei, p) - Lum(oi, p);
    }
    m.bias = std::max(0.0, cross - omc_variance_now - m.mcmc);
    if (total_mcmc > 0 && total_omc > 0) {
      m.scale = total_mcmc / total_omc;
      m.scale_error = std::sqrt(variance_omc / (total_omc * total_omc) + halves * halves / (total_mcmc * total_mcmc));
    } else {  // no light on one side: nothing to compare, and nothing MMLT adds (ScaleIsOff)
      m.scale = std::nan("");
    }
    const double clock_per_sample = t_omc / n;
    m.omc_with *= clock_per_sample;
    m.omc_without *= clock_per_sample;
    return m;
  }

  // The trial's clocks: under --time the seconds each part has sampled (MMLT's bootstrap
  // not counted); under sample budgets their work in the units of mmlt_trial.h's costs,
  // so that a seed's decision is the same in every run, on every machine.
  bool Timed() const { return st_.time_seconds > 0; }
  double McmcClock() const {
    return Timed() ? mcmc_seconds_ - mcmc_clock_base_ - s_.stats.mmlt.bootstrap_seconds : MutationsPerPixel() * kMutationCost;
  }
  double OmcClock() const { return Timed() ? omc_loop_seconds_ : double(s_.spp_done) * OmcSampleCost(omc_method_); }
  // Under sample budgets: the work of the whole loop, and what is left of it.
  double WorkBudget() const {
    return double(spp_target_) * OmcSampleCost(omc_method_) + McmcTargetPerPixel() * kMutationCost;
  }
  double McmcTargetPerPixel() const {
    return chains_ ? double(mcmc_target_) * chains_->EffectiveChains() / double(pixels_) : 0.0;
  }
  double WorkLeft() const {
    return std::max(0.0, double(spp_target_ - s_.spp_done)) * OmcSampleCost(omc_method_) +
           std::max(0.0, McmcTargetPerPixel() - MutationsPerPixel()) * kMutationCost;
  }

  // The OMC film as it is now: the first of the two parts Measure() compares.
  void Snapshot() {
    if (s_.spp_done <= 0) return;
    s_.film->ReadRadiance(&snap_direct_, &snap_indirect_, double(s_.spp_done));
    snap_spp_ = s_.spp_done;
  }

  // Every few passes: the snapshot, then the split and the trial. `budget` is the whole
  // loop's clock (seconds, or work under sample budgets), `left` what remains of it.
  void Check(double budget, double left) {
    if (snap_spp_ <= 0) return Snapshot();
    const std::optional<TrialMeasurement> m = Measure();
    if (!m) return;
    measured_.push_back(*m);
    // The earlier point: the measurement nearest half the time of this one.
    const TrialMeasurement* early = &measured_.front();
    for (const TrialMeasurement& x : measured_)
      if (std::abs(x.t_mcmc - 0.5 * m->t_mcmc) < std::abs(early->t_mcmc - 0.5 * m->t_mcmc)) early = &x;
    if (early->t_mcmc > 0.75 * m->t_mcmc) return;  // too close to tell B from C
    // --mcmc-share auto: the split that makes the predicted error least.
    const McmcError e = FitMcmcError(*early, *m);
    if (st_.mcmc_share_auto) share_ = BestMcmcShare(m->omc_with, e);
    if (std::getenv("SELMLT_DEBUG_MMLT"))
      std::fprintf(stderr,
                   "split: OMC %.4g with MMLT, %.4g without; MMLT %.4g at %.3g %s: B %.4g, C %.4g, bias %.4g: share %.3f\n",
                   m->omc_with, m->omc_without, m->mcmc, m->t_mcmc, Timed() ? "s" : "work", e.b, e.c, m->bias, share_);
    if (gate_pending_ && m->t_mcmc >= kTrialShare * budget) Gate(*m, e, left);
  }

  // --mmlt-gate measured: MMLT stops unless the error it is predicted to leave at the end
  // of the budget, `left` seconds from now, is the lower (mmlt_trial.h). Dropped, the OMC
  // film takes back the mask's samples (no alpha weighs them now), and the time MMLT had
  // is the only cost.
  void Gate(const TrialMeasurement& m, const McmcError& e, double left) {
    gate_pending_ = false;
    RenderStats::Selective& ss = s_.stats.selective;
    if (left <= 0) return;
    const bool scale_off = ScaleIsOff(m);
    if (scale_off && Speaks())
      std::fprintf(stderr,
                   "selective: MMLT's indirect light in its pixels is %.3g x %s's there (+- %.2g): its normalisation "
                   "missed light\n",
                   m.scale, OmcMethodName(omc_method_), m.scale_error);
    // Under sample budgets MMLT's share of what is left is its remaining mutations' work.
    const double share = !Timed()               ? std::max(0.0, McmcTargetPerPixel() - MutationsPerPixel()) * kMutationCost / left
                         : st_.mcmc_share_auto ? BestMcmcShare(m.omc_with, e)
                                               : share_;
    const TrialPrediction p = PredictTrial(m, e, OmcClock(), share, left);
    const double with = p.with_mmlt, without = p.without_mmlt;
    bool keep = p.keep && !scale_off;
    // For the tests of both ends (the decision itself: tests/unit/test_mmlt_trial.cpp).
    if (const char* force = std::getenv("SELMLT_DEBUG_TRIAL")) keep = std::string(force) == "keep";
    ss.trial_with_mmlt = with;
    ss.trial_without_mmlt = without;
    ss.mmlt_trial = keep ? "kept" : "dropped";
    if (Speaks()) {
      char what[64];
      if (Timed())
        std::snprintf(what, sizeof what, "%.1f s", mcmc_seconds_);
      else
        std::snprintf(what, sizeof what, "%.3g mutations/px", MutationsPerPixel());
      std::fprintf(stderr, "selective: trial of %s of MMLT: relMSE predicted %.3g with it, %.3g with %s alone: %s\n", what,
                   with / double(pixels_), without / double(pixels_), OmcMethodName(omc_method_),
                   keep ? "MMLT goes on" : (OmcMethodName(omc_method_) + std::string(" renders the whole image")).c_str());
    }
    if (keep) {
      if (small_bootstrap_) RestartMmlt(left);
      return;
    }
    // Under sample budgets the OMC method gets the work MMLT would have done.
    if (!Timed())
      spp_target_ += std::lround(std::ceil(std::max(0.0, McmcTargetPerPixel() - MutationsPerPixel()) * kMutationCost /
                                           OmcSampleCost(omc_method_)));
    chains_.reset();
    mcmc_film_.reset();
    mcmc_film_odd_.reset();
    ss.decision = "omc";
    omc_weight_.assign(pixels_, 1.0f);
    mask_samples_back_ = true;
  }

  // A kept trial's MMLT again from a whole bootstrap: b and the chains' start states come
  // from it together (the film of a length is b_n x the chains' occupancy, unbiased only
  // when both are the same bootstrap's), so the trial's chains and splats are let go.
  void RestartMmlt(double left) {
    chains_.reset();
    mcmc_film_.reset();
    mcmc_film_odd_.reset();
    measured_.clear();
    mcmc_clock_base_ = mcmc_seconds_;
    const double program_before = s_.stats.program_seconds;
    StartMmlt(Timed() ? left : 0, 1.0);
    mcmc_seconds_ -= s_.stats.program_seconds - program_before;
    if (!chains_) {  // no light this time (StartMmlt said so): as if dropped
      s_.stats.selective.decision = "omc";
      omc_weight_.assign(pixels_, 1.0f);
      mask_samples_back_ = true;
    }
  }

  long SppTarget() const { return st_.spp > 0 ? st_.spp : std::max(kDefaultSpp, st_.mask_spp); }

  // OMC and MMLT passes, each sized to about settings.pass_seconds, the next one being
  // whichever is behind its share of the time (or, under sample budgets, of its target).
  void Loop(std::chrono::steady_clock::time_point t0) {
    const bool timed = st_.time_seconds > 0;
    // The budget is sampling time: program builds (reported apart) do not count.
    auto elapsed_sampling = [&] { return Seconds(t0) - (s_.stats.program_seconds - program_seconds_at_start_); };
    // The mask's samples count towards the target where they are the image's.
    spp_target_ = timed ? 0 : std::max<long>(0, SppTarget() - (mask_samples_back_ ? mask_samples_ : 0));
    double omc_per_spp = omc_seconds_ / double(std::max<long>(1, s_.spp_done + (mask_in_film_ ? 0 : mask_samples_)));
    double mcmc_per_mutation = 0;  // per mutation per chain, measured by the first pass
    long next_check = 1;           // sample budgets: the trial's next check (below)
    auto last_checkpoint = std::chrono::steady_clock::now(), last_split = last_checkpoint;
    share_ = st_.mcmc_share;
    for (;;) {
      const double elapsed = elapsed_sampling();
      // Under a time budget each runs at least once.
      const bool omc_done = timed ? elapsed >= st_.time_seconds : s_.spp_done >= spp_target_;
      const bool mcmc_done =
          !chains_ || (timed ? elapsed >= st_.time_seconds && chains_->MutationsPerChain() > 0
                             : chains_->MutationsPerChain() >= mcmc_target_);
      if (omc_done && mcmc_done) break;
      bool run_mcmc;
      long cap = std::numeric_limits<long>::max();  // samples or mutations per chain this pass may take
      if (!timed && gate_pending_ && chains_) {
        // Under sample budgets the trial's checks fall at fixed shares of each part's
        // target, kTrialShare / 2 apart, each part's passes ending exactly there: the same
        // state, so the same decision, in every run of a seed.
        const double f = 0.5 * kTrialShare * double(next_check);
        const long omc_stop = std::min(spp_target_, long(std::ceil(f * double(spp_target_))));
        const long mcmc_stop = std::min(mcmc_target_, long(std::ceil(f * double(mcmc_target_))));
        if (s_.spp_done >= omc_stop && chains_->MutationsPerChain() >= mcmc_stop) {
          Check(WorkBudget(), WorkLeft());
          ++next_check;
          continue;
        }
        run_mcmc = chains_->MutationsPerChain() < mcmc_stop;
        cap = run_mcmc ? mcmc_stop - chains_->MutationsPerChain() : omc_stop - s_.spp_done;
      } else if (omc_done || mcmc_done) {
        run_mcmc = !mcmc_done;
      } else if (timed) {
        const double every = std::max(0.5, (gate_pending_ ? kTrialShare / 2 : 0.05) * st_.time_seconds);
        if ((st_.mcmc_share_auto || gate_pending_) && Seconds(last_split) >= every) {
          Check(st_.time_seconds, std::max(0.0, st_.time_seconds - elapsed));
          last_split = std::chrono::steady_clock::now();
        }
        run_mcmc = chains_ && mcmc_seconds_ < share_ * (omc_seconds_ + mcmc_seconds_);
      } else {
        run_mcmc = double(chains_->MutationsPerChain()) / double(mcmc_target_) < double(s_.spp_done) / double(spp_target_);
      }
      double want = st_.pass_seconds;
      if (timed) want = std::min(want, std::max(1e-3, st_.time_seconds - elapsed));
      auto t = std::chrono::steady_clock::now();
      if (run_mcmc) {
        long count = st_.pass_size > 0        ? st_.pass_size
                     : mcmc_per_mutation > 0 ? std::clamp<long>(long(want / mcmc_per_mutation), 1, 1 << 16)
                                             : 1;
        if (!timed) count = std::min(count, mcmc_target_ - chains_->MutationsPerChain());
        // In the trial, one launch to the check: a chain of a length below full duty rounds
        // its mutations per launch (mmlt_chain_mutations), so the split must not vary.
        if (cap < std::numeric_limits<long>::max()) count = cap;
        chains_->Mutate(count);
        double dt = Seconds(t);
        mcmc_seconds_ += dt;
        mcmc_per_mutation = dt / double(count);
      } else {
        long count = st_.pass_size > 0 ? st_.pass_size : std::clamp<long>(long(want / std::max(omc_per_spp, 1e-9)), 1, 256);
        if (!timed) count = std::min({count, spp_target_ - s_.spp_done, cap});
        omc_->Run(sample_base_ + s_.spp_done, count);
        s_.spp_done += count;
        double dt = Seconds(t);
        omc_seconds_ += dt;
        omc_loop_seconds_ += dt;
        omc_per_spp = dt / double(count);
      }
      s_.stats.render_seconds = elapsed_sampling();
      if (progress_.Due()) Progress(false, spp_target_);
      if (st_.checkpoint && st_.checkpoint_seconds > 0 && Seconds(last_checkpoint) >= st_.checkpoint_seconds) {
        st_.checkpoint(Compose());
        last_checkpoint = std::chrono::steady_clock::now();
      }
      if (st_.stop && st_.stop->load()) {
        s_.stats.interrupted = true;
        break;
      }
    }
    if (progress_.On()) Progress(true, spp_target_);
  }

  // Loop() for a job of several devices, in step (scale/balance.h): before every pass the
  // members exchange their counts, times and rates; all then run the same kind of pass
  // (whichever part of the job is behind its share), each sized to its own rate, with the
  // work left near a target divided by those rates. The leader's clock decides the time
  // budget and checkpoints, and its measured split (--mcmc-share auto) is everyone's.
  void LoopShared(std::chrono::steady_clock::time_point t0) {
    const bool timed = st_.time_seconds > 0;
    auto elapsed_sampling = [&] { return Seconds(t0) - (s_.stats.program_seconds - program_seconds_at_start_); };
    const double spp_target = timed ? 0 : double(SppTarget());
    const double mpp = st_.mutations_per_pixel > 0 ? st_.mutations_per_pixel : double(SppTarget());
    const double mcmc_target_work = timed ? 0 : mpp * double(pixels_);
    double omc_per_spp = omc_seconds_ / double(std::max<long>(1, sample_base_ + s_.spp_done));
    double mcmc_per_mutation = 0;
    auto last_checkpoint = std::chrono::steady_clock::now(), last_split = last_checkpoint;
    share_ = st_.mcmc_share;
    const bool has_chains = chains_ && !chains_->Empty();
    const double effective = has_chains ? chains_->EffectiveChains() : 0.0;
    enum { kSpp, kOmcWant, kMcmcWork, kMcmcWant, kEffective, kOmcSec, kMcmcSec, kStop, kElapsed, kCheckpoint, kShare, kN };
    const size_t n = size_t(s_.team.Size());
    for (;;) {
      const double elapsed = elapsed_sampling();
      if (s_.team.Leader() && st_.mcmc_share_auto && timed && Seconds(last_split) >= std::max(0.5, 0.05 * st_.time_seconds)) {
        Check(st_.time_seconds, std::max(0.0, st_.time_seconds - elapsed));
        last_split = std::chrono::steady_clock::now();
      }
      double want_s = st_.pass_seconds;
      if (timed) want_s = std::min(want_s, std::max(1e-3, st_.time_seconds - elapsed));
      std::vector<double> mine(kN, 0.0);
      mine[kSpp] = double(s_.spp_done);
      const double fixed = double(st_.pass_size);
      mine[kOmcWant] = fixed > 0 ? fixed : std::clamp(want_s / std::max(omc_per_spp, 1e-9), 1.0, 256.0);
      mine[kMcmcWork] = has_chains ? double(chains_->MutationsPerChain()) * effective : 0.0;
      mine[kMcmcWant] = !has_chains                ? 0.0
                        : fixed > 0                ? fixed * effective
                        : mcmc_per_mutation > 0    ? std::clamp(want_s / mcmc_per_mutation, 1.0, 65536.0) * effective
                                                   : effective;
      mine[kEffective] = effective;
      mine[kOmcSec] = omc_seconds_;
      mine[kMcmcSec] = mcmc_seconds_;
      mine[kStop] = st_.stop && st_.stop->load() ? 1.0 : 0.0;
      mine[kElapsed] = elapsed;
      mine[kCheckpoint] = st_.checkpoint && st_.checkpoint_seconds > 0 && Seconds(last_checkpoint) >= st_.checkpoint_seconds;
      mine[kShare] = share_;
      const auto t_exchange = std::chrono::steady_clock::now();
      const std::vector<double> all = s_.team.Gather(mine);
      s_.stats.job.exchange_seconds += Seconds(t_exchange);
      ++s_.stats.job.exchanges;
      const double* lead = all.data() + size_t(s_.team.LeaderIndex()) * kN;
      double spp = 0, mcmc_work = 0, omc_sec = 0, mcmc_sec = 0;
      bool stop = false, any_chains = false;
      std::vector<double> omc_want(n), mcmc_want(n), pixels_per(n, double(pixels_)), eff(n);
      for (size_t i = 0; i < n; ++i) {
        const double* m = all.data() + i * kN;
        spp += m[kSpp];
        mcmc_work += m[kMcmcWork];
        omc_sec += m[kOmcSec];
        mcmc_sec += m[kMcmcSec];
        stop = stop || m[kStop] > 0;
        any_chains = any_chains || m[kEffective] > 0;
        omc_want[i] = m[kOmcWant] * double(pixels_);
        mcmc_want[i] = m[kMcmcWant];
        eff[i] = m[kEffective];
      }
      share_ = lead[kShare];
      job_spp_ = long(spp);
      job_mutations_ = mcmc_work;
      s_.stats.render_seconds = elapsed;
      if (progress_.Due()) ProgressShared(false, lead[kElapsed], spp_target, mcmc_target_work);
      if (lead[kCheckpoint] > 0) {
        RenderResult r = Compose();
        if (r.stats.job.writes_outputs) st_.checkpoint(r);
        last_checkpoint = std::chrono::steady_clock::now();
      }
      if (stop) {
        s_.stats.interrupted = true;
        break;
      }
      const double el = lead[kElapsed];
      const bool omc_done = timed ? el >= st_.time_seconds : spp >= spp_target;
      const bool mcmc_done = !any_chains || (timed ? el >= st_.time_seconds && mcmc_work > 0 : mcmc_work >= mcmc_target_work);
      if (omc_done && mcmc_done) break;
      bool run_mcmc;
      if (omc_done || mcmc_done)
        run_mcmc = !mcmc_done;
      else if (timed)
        run_mcmc = mcmc_sec < share_ * (omc_sec + mcmc_sec);
      else
        run_mcmc = mcmc_work / mcmc_target_work < spp / spp_target;
      const std::vector<long> counts =
          run_mcmc ? ShareOutPass(mcmc_want, eff, timed ? 0.0 : mcmc_target_work - mcmc_work)
                   : ShareOutPass(omc_want, pixels_per, timed ? 0.0 : (spp_target - spp) * double(pixels_));
      const long count = counts[size_t(s_.team.Index())];
      if (count <= 0) continue;
      auto t = std::chrono::steady_clock::now();
      if (run_mcmc) {
        chains_->Mutate(count);
        const double dt = Seconds(t);
        mcmc_seconds_ += dt;
        mcmc_per_mutation = dt / double(count);
      } else {
        omc_->Run(sample_base_ + s_.spp_done, count);
        s_.spp_done += count;
        const double dt = Seconds(t);
        omc_seconds_ += dt;
        omc_loop_seconds_ += dt;
        omc_per_spp = dt / double(count);
      }
    }
    if (st_.progress) {
      std::vector<double> mine = {double(s_.spp_done),
                                  has_chains ? double(chains_->MutationsPerChain()) * effective : 0.0,
                                  elapsed_sampling()};
      const std::vector<double> all = s_.team.Gather(mine);
      double el = 0;
      job_spp_ = 0;
      job_mutations_ = 0;
      for (size_t i = 0; i < n; ++i) {
        job_spp_ += long(all[i * 3]);
        job_mutations_ += all[i * 3 + 1];
        el = std::max(el, all[i * 3 + 2]);
      }
      ProgressShared(true, el, spp_target, mcmc_target_work);
    }
  }

  void ProgressShared(bool final, double el, double spp_target, double mcmc_target_work) {
    double remaining = 0;
    if (st_.time_seconds > 0) {
      remaining = std::max(0.0, st_.time_seconds - el);
    } else if (spp_target > 0) {
      double f = double(job_spp_) / spp_target;
      if (mcmc_target_work > 0 && job_mutations_ > 0) f = std::min(f, job_mutations_ / mcmc_target_work);
      remaining = f > 0 ? el * (1 - f) / f : 0;
    }
    progress_.Print("selective [" + std::to_string(s_.team.Size()) + " devices]  " + OmcMethodName(omc_method_) + " " +
                        std::to_string(job_spp_) + " spp" + MmltProgress(job_mutations_ / double(pixels_)) + "  " +
                        ElapsedRemaining(el, remaining),
                    final);
  }

  // The progress line's MMLT part: only while MMLT runs (none, or dropped by its trial: nothing).
  std::string MmltProgress(double mutations_per_pixel) const {
    if (!chains_ && !(s_.team.Shared() && mutations_per_pixel > 0)) return "";
    char b[64];
    std::snprintf(b, sizeof b, "  mmlt %.4g mutations/px", mutations_per_pixel);
    return b;
  }

  double MutationsPerPixel() const {
    return chains_ ? double(chains_->MutationsPerChain()) * chains_->EffectiveChains() / double(pixels_) : 0.0;
  }

  void Progress(bool final, long spp_target) {
    const double el = s_.stats.render_seconds;
    double remaining = 0;
    if (st_.time_seconds > 0) {
      remaining = std::max(0.0, st_.time_seconds - el);
    } else if (spp_target > 0) {
      double f = double(s_.spp_done) / double(spp_target);
      if (chains_) f = std::min(f, double(chains_->MutationsPerChain()) / double(mcmc_target_));
      remaining = f > 0 ? el * (1 - f) / f : 0;
    }
    // The image's samples: the mask's too where they are part of it.
    const long spp = s_.spp_done + (mask_samples_back_ ? mask_samples_ : 0);
    progress_.Print(std::string("selective  ") + OmcMethodName(omc_method_) + " " + std::to_string(spp) + " spp" +
                        MmltProgress(MutationsPerPixel()) + "  " + ElapsedRemaining(el, remaining),
                    final);
  }

  // The image so far: the OMC film, the MMLT film, and their composite.
  RenderResult Compose() {
    RenderResult r = s_.Result();  // the OMC film, normalised by its samples per pixel
    r.stats.selective.omc_spp = s_.spp_done;
    if (mask_samples_back_) {
      // Two independent means by their counts (the film's indices go on after the mask's,
      // or the mask's are the --omc auto trial's, under seeds of their own).
      const double n = double(s_.spp_done), k = double(mask_samples_);
      for (auto [im, mask] : {std::pair{&r.direct, &mask_direct_}, std::pair{&r.indirect, &mask_indirect_}})
        for (size_t i = 0; i < im->data.size(); ++i)
          im->data[i] = float((n * double(im->data[i]) + k * double(mask->data[i])) / (n + k));
      r.stats.selective.omc_spp += mask_samples_;
      if (loser_trial_) {
        const LoserTrial& l = *loser_trial_;
        const double w = LoserTrialWeight(l.winner, l.loser, l.normaliser, l.slope, double(r.stats.selective.omc_spp));
        for (auto [im, other] : {std::pair{&r.direct, &l.direct}, std::pair{&r.indirect, &l.indirect}})
          for (size_t i = 0; i < im->data.size(); ++i)
            im->data[i] = float((1 - w) * double(im->data[i]) + w * double(other->data[i]));
        r.stats.selective.trial_merge_weight = w;
      }
    }
    std::vector<double> meet = {0.0};  // meet first: the merge's time is its own
    s_.team.SumAll(meet);
    const auto t_merge = std::chrono::steady_clock::now();
    const size_t bytes0 = s_.team.BytesSent();
    MergeImages(s_.team, double(s_.spp_done), {&r.direct, &r.indirect});
    r.mask = mask_;
    const int w = s_.film->width, h = s_.film->height;
    r.indirect_omc = r.indirect;
    r.indirect_mcmc = Image(w, h, 3);
    Image mcmc_direct(w, h, 3);
    if (chains_) {
      Image odd_direct, odd_indirect;
      r.stats.nonfinite_film_values += ReadMcmc(&mcmc_direct, &r.indirect_mcmc, &odd_direct, &odd_indirect);
      for (size_t i = 0; i < mcmc_direct.data.size(); ++i) {
        mcmc_direct.data[i] += odd_direct.data[i];
        r.indirect_mcmc.data[i] += odd_indirect.data[i];
      }
      RenderStats::Mmlt& m = r.stats.mmlt;
      m.mutations_per_chain = chains_->MutationsPerChain();
      m.mutations_per_pixel = MutationsPerPixel();
      m.mutations_per_second = mcmc_seconds_ > m.bootstrap_seconds
                                   ? m.mutations_per_pixel * double(pixels_) / (mcmc_seconds_ - m.bootstrap_seconds)
                                   : 0;
      MergeMmlt(s_.team, m, size_t(st_.max_depth) + 2, m.mutations_per_pixel, &mcmc_direct, &r.indirect_mcmc);
    }
    MergeStats(s_.team, r.stats);
    r.stats.job.writes_outputs = !s_.team.Shared() || s_.team.Leader();
    if (s_.team.Shared()) {
      r.stats.job.merge_bytes = s_.team.BytesSent() - bytes0;
      r.stats.job.merge_seconds = Seconds(t_merge);
    }
    if (mask_.alpha.empty()) return r;  // interrupted before the mask: the OMC image as it is
    const bool binary = st_.composite == Composite::kBinary;
    const bool with_mcmc = s_.stats.selective.decision != "omc";
    if (with_mcmc && st_.mmlt_normalisation == MmltNormalisation::kOmc) NormaliseByOmc(r.indirect, &r.indirect_mcmc);
    for (size_t p = 0; p < pixels_; ++p) {
      const float a = mask_.alpha[p];
      // Binary (eq. 5-6): I_omc (1 - a) / (1 - eps) = I_omc where a = eps, else 0;
      // I_mmlt / a where a = 1, else 0. Blend (eq. 3): I_omc (1 - a) + I_mmlt.
      const bool hard = with_mcmc && a >= 1.0f;
      const float w_omc = !with_mcmc ? 1.0f : binary ? (hard ? 0.0f : 1.0f) : omc_weight_[p];
      const float w_mcmc = !with_mcmc ? 0.0f : binary ? (hard ? 1.0f : 0.0f) : 1.0f;
      for (int c = 0; c < 3; ++c) {
        size_t i = p * 3 + c;
        r.indirect_omc.data[i] *= w_omc;
        r.indirect_mcmc.data[i] *= w_mcmc;
        r.indirect.data[i] = r.indirect_omc.data[i] + r.indirect_mcmc.data[i];
        r.direct.data[i] += mcmc_direct.data[i];
      }
    }
    return r;
  }

  // MMLT's indirect image, scaled per mask class (alpha = 1, alpha = eps) so that its total
  // there equals alpha x the OMC image's total. MMLT's own scale is its bootstrap's b,
  // heavy-tailed exactly where the mask sends the chains and low in most runs (the hard
  // pixels' mean at 30 s: glass torus 0.78, lantern 0.95, bathroom 0.70), and its split
  // between the classes is the bootstrap's until the chains have crossed between them by
  // accepted large steps. The OMC image estimates the same integrals with every path
  // length and MIS at once: its class totals are right (1.00-1.07 in those renders), while
  // MMLT keeps the shape within each class. A ratio of two consistent estimators:
  // consistent, with a bias of the order of the OMC total's relative variance. Where MMLT
  // has put nothing in a class, alpha x I_omc stands in for it, so no light is lost.
  // Not the default: light MMLT has not found within the class (the lantern's glint: 0.02
  // where the reference has 7.3) is spread over the pixels it did find, which doubles
  // relMSE on the lantern and bathroom and triples it on the torus; per mask region
  // instead of per class it was no better, and 7x worse on the bathroom at one seed
  // (bench/RESULTS.md, "MMLT normalised by the OMC passes").
  void NormaliseByOmc(const Image& omc, Image* mcmc) const {
    double t_omc[2] = {0, 0}, t_mcmc[2] = {0, 0};
    for (size_t p = 0; p < pixels_; ++p) {
      const int k = mask_.alpha[p] >= 1.0f ? 1 : 0;
      t_omc[k] += double(mask_.alpha[p]) * Lum(omc, p);
      t_mcmc[k] += Lum(*mcmc, p);
    }
    for (size_t p = 0; p < pixels_; ++p) {
      const int k = mask_.alpha[p] >= 1.0f ? 1 : 0;
      for (int c = 0; c < 3; ++c) {
        float& v = mcmc->data[p * 3 + c];
        v = t_mcmc[k] > 0 ? float(double(v) * t_omc[k] / t_mcmc[k]) : mask_.alpha[p] * omc.data[p * 3 + c];
      }
    }
  }

  // MMLT's two half-images scaled as NormaliseByOmc scales their sum (where the sum is
  // black, each half holds half of what stands in for it).
  void NormaliseHalvesByOmc(const Image& omc, Image* even, Image* odd) const {
    Image sum = *even;
    for (size_t i = 0; i < sum.data.size(); ++i) sum.data[i] += odd->data[i];
    Image scaled = sum;
    NormaliseByOmc(omc, &scaled);
    for (size_t i = 0; i < sum.data.size(); ++i) {
      if (sum.data[i] > 0) {
        const double f = double(scaled.data[i]) / double(sum.data[i]);
        even->data[i] = float(double(even->data[i]) * f);
        odd->data[i] = float(double(odd->data[i]) * f);
      } else {
        even->data[i] = odd->data[i] = 0.5f * scaled.data[i];
      }
    }
  }

  RenderSession& s_;
  const RenderSettings& st_;
  OmcMethod omc_method_ = OmcMethod::kIbpt;  // the OMC method: st_.omc, or what --omc auto chose
  const size_t pixels_;
  std::unique_ptr<SamplePasses> omc_;
  std::unique_ptr<DeviceFilm> mcmc_film_, mcmc_film_odd_;
  std::unique_ptr<MmltChains> chains_;
  std::vector<GBufferTexel> gbuffer_;
  Mask mask_;
  std::vector<float> omc_weight_;  // 1 - alpha (1 where MMLT does not run)
  long mcmc_target_ = 0;           // mutations per chain, under sample budgets
  long spp_target_ = 0;            // OMC samples per pixel of the loop, under sample budgets
  double omc_seconds_ = 0, mcmc_seconds_ = 0;
  double program_seconds_at_start_ = 0;
  double omc_loop_seconds_ = 0;  // the OMC passes of the loop (the film's samples when MMLT runs)
  double mcmc_clock_base_ = 0;   // MMLT's seconds before its chains of now (a kept trial's)
  bool small_bootstrap_ = false;  // the chains of now start from a trial's share of the bootstrap
  std::vector<float> rel_weight_;     // relMSE's weight of each pixel, from the mask's image
  Image snap_direct_, snap_indirect_;  // the OMC film at the snapshot (Measure)
  long snap_spp_ = 0;
  std::vector<TrialMeasurement> measured_;  // every Check's (Measure), for FitMcmcError
  bool gate_pending_ = false;       // --mmlt-gate measured: the trial has not decided yet
  Image mask_direct_, mask_indirect_;  // the mask's OMC images, kept for a trial that drops MMLT
  bool mask_samples_back_ = false;  // it did (or they are --omc auto's): part of the OMC image
  long mask_samples_ = 0;           // samples per pixel of the mask's images
  bool mask_in_film_ = false;       // they are the film's first samples (no --omc auto trial)
  // --omc auto: the chosen method's two trial renders, direct and indirect apart, with
  // their samples per pixel each and the seconds both took: the mask's samples.
  struct TrialRenders {
    Image direct[2], indirect[2];
    long spp = 0;
    double seconds = 0;
  };
  std::optional<TrialRenders> chosen_trial_;
  // --omc auto chose PT: IBPT's trial (its two renders' mean, and what weighs it against PT's
  // image: LoserTrialWeight), merged into the image where no MMLT runs.
  struct LoserTrial {
    OmcTrial winner, loser;
    Image normaliser, direct, indirect;
    double slope = 1;
  };
  std::optional<LoserTrial> loser_trial_;
  double share_ = 0.5;       // MMLT's share of the sampling time now
  long local_half_ = 0;      // this member's samples per pixel after the mask's first half
  long sample_base_ = 0;     // the first OMC sample index of the film (past the mask's when MMLT runs)
  long job_spp_ = 0;         // a job of several: OMC samples per pixel of all members
  double job_mutations_ = 0; // and their mutations
  ProgressLine progress_;    // the loop's progress line (the leader's, in a job of several)
};

}  // namespace

RenderResult RenderSelective(RenderSession& s) { return Selective(s).Run(); }

}  // namespace selmlt
