// Multiplexed Metropolis light transport over the whole image (--method mmlt), and
// Kelemen et al.'s combination of its chains with their own large steps (--method mis):
// one chain population (render/mmlt_chains.h) run in a pass loop to the budget.
#include "render/mmlt_chains.h"

#include "cl/device_calls.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace selmlt {

namespace {

// Under a time budget the bootstrap runs for this share of it, and a bootstrap of the
// default size stops short of it after the larger share.
constexpr double kBootstrapShare = 0.05;
constexpr double kBootstrapMaxShare = 0.2;
// Mutations per pixel without --mutations-per-pixel or --time.
constexpr double kDefaultMpp = 16.0;

}  // namespace

cl::Buffer UploadImportance(RenderSession& s, const std::vector<float>& indirect, const std::vector<float>& direct) {
  const size_t pixels = size_t(s.film->width) * s.film->height;
  if (indirect.size() != pixels || direct.size() != pixels)
    throw std::invalid_argument("the importance has " + std::to_string(indirect.size()) + " pixels, the image " +
                                std::to_string(pixels));
  std::vector<float> planes(indirect);
  planes.insert(planes.end(), direct.begin(), direct.end());
  cl::Buffer b = AllocateBuffer(s.dc, CL_MEM_READ_ONLY, planes.size() * sizeof(float), "the importance buffer",
                                planes.data());
  return b;
}

RenderResult RenderMmlt(RenderSession& s) {
  const RenderSettings& st = s.settings;
  const size_t pixels = size_t(s.film->width) * s.film->height;
  ValidateMmltSettings(st);
  std::vector<float> alpha = st.importance;
  if (alpha.empty()) alpha.assign(pixels, 1.0f);
  if (alpha.size() != pixels)
    throw std::invalid_argument("the importance has " + std::to_string(alpha.size()) + " pixels, the image " +
                                std::to_string(pixels));
  for (float a : alpha)
    if (!(a > 0.0f && a <= 1.0f)) throw std::invalid_argument("importance values must lie in (0, 1]");

  MmltConfig cfg;
  cfg.min_length = st.mmlt_light == MmltLight::kIndirect ? SL_DIRECT_MAX_LENGTH + 1 : 1;
  cfg.max_length = st.max_depth + 1;
  s.mmlt_chains = 0;
  if (cfg.min_length > cfg.max_length) {
    std::fprintf(stderr, "mmlt: no path of three segments or more within --max-depth %d: nothing to render\n",
                 st.max_depth);
    return s.Result();
  }
  auto t_start = std::chrono::steady_clock::now();
  cfg.importance = UploadImportance(s, alpha, alpha);
  cfg.splat_direct = s.film->splat_direct;
  cfg.splat_indirect = s.film->splat_indirect;
  cfg.chains = st.chains;
  cfg.bootstrap = st.bootstrap;
  cfg.bootstrap_seconds = st.time_seconds > 0 ? kBootstrapShare * st.time_seconds : 0;
  cfg.bootstrap_max_seconds = st.time_seconds > 0 ? kBootstrapMaxShare * st.time_seconds : 0;
  if (st.time_seconds <= 0 || st.mutations_per_pixel > 0)
    cfg.expected_mutations = long(std::min(1e15, (st.mutations_per_pixel > 0 ? st.mutations_per_pixel : kDefaultMpp) *
                                                     double(pixels)));
  cfg.kelemen_mis = st.method == Method::kMis;
  MmltChains chains(s, cfg);
  // In a job of several devices, MMLT runs if any device's bootstrap found light.
  std::vector<double> any = {chains.Empty() ? 0.0 : 1.0};
  s.team.SumAll(any);
  if (chains.Empty()) {
    s.stats.render_seconds = Seconds(t_start);
    if (any[0] == 0) {
      if (!s.team.Shared() || s.team.Leader())
        std::fprintf(stderr, "mmlt: no bootstrap path of %d..%d segments carries light: the image is black\n",
                     cfg.min_length, cfg.max_length);
      return s.Result();
    }
    // In a job of several devices this one takes part in the others' passes with no work
    // of its own (its bootstrap's samples still count in the pooled b).
    PassPlan idle;
    idle.work_per_count = 0;
    idle.rate_unit = "mutations";
    idle.unit = "mutations/px";
    PassLoop loop(s, MethodName(st.method), idle);
    loop.Run([](long, long) {});
    return s.Result();
  }
  s.mmlt_chains = s.stats.mmlt.chains;
  const double effective = chains.EffectiveChains();
  s.mmlt_effective_chains = effective;

  PassPlan plan;
  plan.unit = "mutations/px";
  plan.rate_unit = "mutations";
  plan.work_per_count = effective;
  plan.shown_per_count = effective / double(pixels);
  plan.max_per_pass = 1 << 16;
  const double bootstrap_seconds = s.stats.mmlt.bootstrap_seconds;
  if (st.time_seconds > 0) {
    plan.budget_seconds = std::max(0.01, st.time_seconds - bootstrap_seconds);
  } else {
    double mpp = st.mutations_per_pixel > 0 ? st.mutations_per_pixel : kDefaultMpp;
    plan.target = std::max<long>(1, std::lround(std::ceil(mpp * double(pixels) / effective)));
  }
  if (st.mutations_per_pixel > 0 && st.time_seconds > 0)
    plan.target = std::max<long>(1, std::lround(std::ceil(st.mutations_per_pixel * double(pixels) / effective)));
  PassLoop loop(s, MethodName(st.method), plan);
  loop.Run([&](long, long count) {
    chains.Mutate(count);
    s.splat_gain[0] = chains.Gain(0);
    s.splat_gain[1] = chains.Gain(1);
  });
  s.stats.render_seconds += bootstrap_seconds;
  chains.FinishStats();
  return s.Result();
}

}  // namespace selmlt
