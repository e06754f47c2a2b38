// The whole importance pipeline on one OMC render (METHOD.md section 3).
//
// The order is the point: the automatic decision (regions -> the rule's value per region
// -> threshold) comes first, the Lambertian heuristic next because it is a blanket guess,
// then the user's overrides because a person naming an object knows better than either,
// and last the pixels the OMC method cannot render at all, because no choice can make OMC
// render them: leaving them at eps would leave them (nearly) black.
#include "selmlt/mask.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unordered_set>

#include "mask/mask_internal.h"

namespace selmlt {
namespace {

// Messages name the command-line option, since that is what the user has to change.
void ValidateSettings(const MaskSettings& s) {
  if (!(s.hard_variance > 0.f) || std::isinf(s.hard_variance))
    throw std::invalid_argument("--hard-variance " + std::to_string(s.hard_variance) + ": must be a finite value > 0");
  if (s.median != 3 && s.median != 5)
    throw std::invalid_argument("--median " + std::to_string(s.median) + ": must be 3 or 5");
  // Negated comparisons, so that NaN fails them too.
  if (!(s.eps > 0.f && s.eps < 1.f))
    throw std::invalid_argument("--eps " + std::to_string(s.eps) + ": must be in (0, 1)");
  if (!(s.threshold > 0.f && s.threshold <= 1.f))
    throw std::invalid_argument("--threshold " + std::to_string(s.threshold) + ": must be in (0, 1]");
  if (!(s.tau >= 0.f) || std::isinf(s.tau))
    throw std::invalid_argument("--tau " + std::to_string(s.tau) + ": must be a finite value >= 0");
  if (s.connectivity != 4 && s.connectivity != 8)
    throw std::invalid_argument("--connectivity " + std::to_string(s.connectivity) + ": must be 4 or 8");
}

// Which objects and which materials one override names. Resolved once per override
// rather than per pixel, and checked here so that a typo fails loudly instead of silently
// doing nothing.
struct OverrideTarget {
  std::vector<char> objects, materials;
};

OverrideTarget Resolve(const MaskOverride& o, const std::vector<std::string>& object_names,
                       const std::vector<std::string>& mesh_names, const std::vector<std::string>& material_names) {
  // glTF names are optional, so unnamed objects have "" names; an empty override would
  // silently hit all of them, which nobody means.
  if (o.name.empty()) throw std::invalid_argument("--override: empty name");
  OverrideTarget t;
  t.objects.assign(std::max(object_names.size(), mesh_names.size()), 0);
  t.materials.assign(material_names.size(), 0);
  bool any = false;
  auto mark = [&](const std::vector<std::string>& names, std::vector<char>& set) {
    for (size_t i = 0; i < names.size(); ++i)
      if (names[i] == o.name) {
        set[i] = 1;
        any = true;
      }
  };
  mark(object_names, t.objects);
  mark(mesh_names, t.objects);
  mark(material_names, t.materials);
  if (!any) throw std::invalid_argument("--override " + o.name + ": no object, mesh or material of that name");
  return t;
}

// Ids out of range of the name lists simply match nothing: the G-buffer's -1 for a miss
// is the common case.
bool Hits(const std::vector<char>& set, int id) { return id >= 0 && size_t(id) < set.size() && set[size_t(id)]; }

}  // namespace

void CheckOverrides(const std::vector<MaskOverride>& overrides, const std::vector<std::string>& object_names,
                    const std::vector<std::string>& mesh_names, const std::vector<std::string>& material_names) {
  for (const MaskOverride& o : overrides) Resolve(o, object_names, mesh_names, material_names);
}

Mask BuildMask(const MaskSamples& samples, const std::vector<GBufferTexel>& gbuffer, const MaskSettings& settings,
               const std::vector<MaskOverride>& overrides, const std::vector<std::string>& object_names,
               const std::vector<std::string>& mesh_names, const std::vector<std::string>& material_names,
               int omc_unreachable_flags, const std::vector<int>& lambertian_materials) {
  ValidateSettings(settings);
  const Image& indirect = samples.indirect;
  mask_detail::RequireDimensions("BuildMask", indirect.width, indirect.height);
  mask_detail::RequireSize("BuildMask", "the G-buffer", gbuffer.size(), indirect.pixels());
  // All overrides are resolved before any work, so a bad name fails before the (cheap,
  // but still) image passes and before any partial result exists.
  std::vector<OverrideTarget> targets;
  targets.reserve(overrides.size());
  for (const MaskOverride& o : overrides) targets.push_back(Resolve(o, object_names, mesh_names, material_names));

  Mask m;
  m.regions = ConnectedRegions(gbuffer, indirect.width, indirect.height, settings.connectivity, &m.region_count);
  switch (settings.rule) {
    case MaskRule::kVariance:
      m.aggregated = RegionRelativeVariance(samples, m.regions, &m.noise);
      // Pixels that see nothing get indirect light only from a neighbour's splats through
      // the pixel filter: rare and faint, a large relative variance of no light at all.
      for (size_t i = 0; i < gbuffer.size(); ++i)
        if (gbuffer[i].flags & SL_GB_MISS) m.aggregated[i] = m.noise[i] = 0.f;
      m.alpha = Threshold(m.aggregated, settings.hard_variance, settings.eps);
      break;
    case MaskRule::kPaper:
      m.noise = ImpulseNoise(indirect, settings.median);
      m.aggregated = AggregateRegions(m.noise, m.regions, settings.tau);
      m.alpha = Threshold(m.aggregated, settings.threshold, settings.eps);
      break;
  }

  const std::unordered_set<int> lambertian(lambertian_materials.begin(), lambertian_materials.end());
  if (!lambertian.empty())
    for (size_t i = 0; i < gbuffer.size(); ++i)
      if (gbuffer[i].material >= 0 && lambertian.count(gbuffer[i].material)) m.alpha[i] = settings.eps;

  // In the order given, each over the previous: later overrides win.
  for (size_t k = 0; k < overrides.size(); ++k) {
    const float a = overrides[k].mcmc ? 1.f : settings.eps;
    for (size_t i = 0; i < gbuffer.size(); ++i)
      if (Hits(targets[k].objects, gbuffer[i].object) || Hits(targets[k].materials, gbuffer[i].material))
        m.alpha[i] = a;
  }

  if (omc_unreachable_flags != 0)
    for (size_t i = 0; i < gbuffer.size(); ++i)
      if ((gbuffer[i].flags & omc_unreachable_flags) != 0) m.alpha[i] = 1.f;

  const size_t hard = size_t(std::count(m.alpha.begin(), m.alpha.end(), 1.f));
  m.hard_share = m.alpha.empty() ? 0.0 : double(hard) / double(m.alpha.size());
  return m;
}

}  // namespace selmlt
