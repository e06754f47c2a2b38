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

struct MaskSettings {
  int median = 3;          // neighbourhood of the median filter: 3 (3x3) or 5 (5x5)
  float eps = 0.1f;        // importance of the pixels OMC renders; must be in (0, 1)
  float threshold = 0.5f;  // T: aggregated noise at or above it -> alpha = 1
  float tau = 0.02f;       // noise values at or below it take no part in a region's aggregate
  int connectivity = 4;    // 4 or 8: neighbours that join pixels into a region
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
  std::vector<float> noise;    // normalised impulse noise (steps 2-4)
  std::vector<int> regions;    // region id per pixel (step 6)
  int region_count = 0;
  std::vector<float> aggregated;  // per-region 0.5 (avg + max) (steps 7-8)
  std::vector<float> alpha;    // the importance, eps or 1
  double hard_share = 0;       // share of pixels with alpha = 1
};

// The whole pipeline on one OMC render: noise of `indirect`, regions of `gbuffer`,
// aggregation, threshold, then the overrides (later ones win), then pixels that the OMC
// method cannot render (`omc_unreachable`, flags of SL_GB_*; 0 = none) forced to 1.
// `object_names[i]` / `mesh_names[i]` are object i's names, `material_names[m]` material
// m's. Throws std::invalid_argument for bad settings or an override that names nothing.
Mask BuildMask(const Image& indirect, const std::vector<GBufferTexel>& gbuffer, const MaskSettings& settings,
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
