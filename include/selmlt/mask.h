// The importance alpha of the selective method (METHOD.md section 3): where the noise of
// a short OMC render says ordinary Monte Carlo fails, alpha = 1 (MMLT renders the
// indirect light there); elsewhere alpha = eps (OMC does). Each stage is a function of
// plain arrays so that it can be tested on small images with known answers.
#pragma once

#include <selmlt/device_types.h>
#include <selmlt/image.h>

#include <string>
#include <vector>

namespace selmlt {

// What makes a region hard.
enum class MaskRule {
  // The OMC estimator's relative variance per sample in the region, from two independent
  // parts of the mask's samples (RegionRelativeVariance): scale-free, so a region's
  // verdict does not depend on the rest of the image, and 0 for a noiseless image.
  kVariance,
  // METHOD.md section 3 as the paper has it: impulse noise normalised by the image's
  // maximum, 0.5 (average + maximum) per region, against `threshold`.
  kPaper,
};

struct MaskSettings {
  MaskRule rule = MaskRule::kVariance;
  // kVariance: a region whose relative variance per sample is at least this is hard
  // (OMC needs V samples per pixel for a relative error of 1 there). Measured at 16 spp of
  // IBPT: diffuse regions 0.3-3; the floor lamps' table 10; glass and mirror spheres and
  // caustic-lit floors 8-30; a wall that caught one firefly 90-100; a mirror or glass
  // screen in the bathroom 250-290, the glass torus 2000-3000 when a firefly is caught,
  // the water 1000-6000 (bench/RESULTS.md, "The variance mask").
  float hard_variance = 128.f;
  int median = 3;          // kPaper: neighbourhood of the median filter: 3 (3x3) or 5 (5x5)
  float eps = 0.1f;        // importance of the pixels OMC renders; must be in (0, 1)
  float threshold = 0.5f;  // kPaper: T, aggregated noise at or above it -> alpha = 1
  float tau = 0.02f;       // kPaper: noise values at or below it take no part in a region's aggregate
  int connectivity = 4;    // 4 or 8: neighbours that join pixels into a region
};

// The mask's input: the OMC indirect image of its `spp` samples per pixel, and the mean of
// the first `first_spp` of them (0 < first_spp < spp for kVariance; kPaper needs only
// `indirect`). The two parts are independent, so their difference measures the variance.
struct MaskSamples {
  Image indirect;
  Image first;
  long spp = 0, first_spp = 0;
};

// Steps 2-4: per channel |pixel - median of its n x n neighbourhood| (the neighbourhood
// clipped at the image border), the maximum over the RGB channels, divided by the image's
// maximum so that it is 1 there (all 0 if the image has no noise). Non-finite inputs
// count as 0. `median` must be 3 or 5.
std::vector<float> ImpulseNoise(const Image& indirect, int median);

// Step 6: connected regions of pixels whose first hit is the same object with the same
// material (both -1 for pixels that see nothing: those form regions too), 4- or
// 8-connected. Returns a region id per pixel, 0 .. count-1, numbered in scan order of
// each region's first pixel; `count` (if given) receives the number of regions.
std::vector<int> ConnectedRegions(const std::vector<GBufferTexel>& gbuffer, int width, int height,
                                  int connectivity, int* count = nullptr);

// Steps 7-8: per region, the average and the maximum of its values above tau (0 and 0 if
// there are none), and every pixel of the region set to 0.5 * (average + maximum).
std::vector<float> AggregateRegions(const std::vector<float>& noise, const std::vector<int>& regions,
                                    float tau);

// kVariance: per region, the relative variance per sample of the OMC estimate of its
// luminance, sum_p Var_p / (n mean^2), with each pixel's per-sample variance Var_p from the
// two parts (the first `first_spp` samples against the other spp - first_spp):
// E (m1 - m2)^2 = Var_p (1 / k1 + 1 / k2). Every pixel gets its region's value; a region
// without light gets 0 (and BuildMask gives 0 to pixels that see nothing). `per_pixel`
// (if given) receives Var_p over its region's mean squared. Non-finite pixels take no part.
std::vector<float> RegionRelativeVariance(const MaskSamples& samples, const std::vector<int>& regions,
                                          std::vector<float>* per_pixel = nullptr);

// Step 5: eps where value < threshold, else 1.
std::vector<float> Threshold(const std::vector<float>& values, float threshold, float eps);

// A manual override (--override NAME=mcmc|omc): every pixel whose first hit is an object
// whose glTF node or mesh name is NAME, or whose material is named NAME, gets alpha = 1
// (mcmc) or eps (omc).
struct MaskOverride {
  std::string name;
  bool mcmc = true;
};

// Throws std::invalid_argument (naming the override) if an override's name is empty or
// matches no object, mesh or material: BuildMask's check, for callers that want it before
// any rendering.
void CheckOverrides(const std::vector<MaskOverride>& overrides, const std::vector<std::string>& object_names,
                    const std::vector<std::string>& mesh_names, const std::vector<std::string>& material_names);

// What the mask stages made, kept so that each can be written out and looked at.
struct Mask {
  // kPaper: normalised impulse noise (steps 2-4); kVariance: each pixel's variance per
  // sample over its region's mean squared.
  std::vector<float> noise;
  std::vector<int> regions;    // region id per pixel (step 6)
  int region_count = 0;
  // The region's value the threshold judges: kPaper 0.5 (avg + max) (steps 7-8),
  // kVariance its relative variance per sample.
  std::vector<float> aggregated;
  std::vector<float> alpha;    // the importance, eps or 1
  double hard_share = 0;       // share of pixels with alpha = 1
};

// The whole pipeline on one OMC render: regions of `gbuffer`, the rule's value per region
// (kVariance: RegionRelativeVariance; kPaper: noise of `indirect`, aggregation), the
// threshold, then the overrides (later ones win), then pixels that the OMC
// method cannot render (`omc_unreachable`, flags of SL_GB_*; 0 = none) forced to 1.
// `object_names[i]` / `mesh_names[i]` are object i's names, `material_names[m]` material
// m's. Throws std::invalid_argument for bad settings or an override that names nothing.
Mask BuildMask(const MaskSamples& samples, const std::vector<GBufferTexel>& gbuffer, const MaskSettings& settings,
               const std::vector<MaskOverride>& overrides, const std::vector<std::string>& object_names,
               const std::vector<std::string>& mesh_names, const std::vector<std::string>& material_names,
               int omc_unreachable_flags, const std::vector<int>& lambertian_materials = {});

// For the binary composite's anti-aliasing: pixels where the mask changes (a 4-neighbour
// has another alpha) and that lie on a G-buffer edge (a 4-neighbour hits another object
// or material, or its depth or normal differs markedly) are smoothed in the tone-mapped
// 8-bit-range image `ldr` (RGB in [0, 1]) by a 3x3 filter over their neighbours on the
// same side of the edge and across it, so region borders do not stair-step. Returns the
// number of pixels changed.
size_t AntiAliasMaskEdges(Image* ldr, const std::vector<float>& alpha, const std::vector<GBufferTexel>& gbuffer);

}  // namespace selmlt
