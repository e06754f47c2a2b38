/* KHR_materials_dispersion: the index of refraction of a dispersive material depends on
 * the wavelength, so a path that scatters at one is a path of one wavelength.
 *
 * Each sample has one wavelength, drawn from the connect stream's spare dimension of
 * vertex 1 (sampling/dims.h): every vertex of a path sees the same one, IBPT's camera and
 * light sub-paths of a sample share it, an MMLT chain mutates it like any coordinate, and
 * the Sobol source stratifies it per pixel. The RGB image is the integral over wavelength
 * of each path's contribution weighted by the bin colours of sampling/spectrum.h, whose
 * mean is 1 per channel; a path without a dispersive vertex does not depend on the
 * wavelength, and its weight's expectation (1, 1, 1) is applied exactly instead. So a
 * path carries W (spectrum.h) from its first dispersive vertex on, once. Which vertices
 * count is a property of the path, the same for every strategy that makes it: the vertices
 * it scatters at. Its emitter does not count (a light sub-path starts there and never
 * asks), so the camera side asks only where it scatters (after the emitter it may see
 * there is added), and MIS weighs one path alike from both sides, at one wavelength. */
#ifndef SL_DISPERSION_H
#define SL_DISPERSION_H

#include "sampling/spectrum.h"

/* At a vertex its path scatters from (sampled or evaluated next): a dispersive material
 * gets the ior of the sample's wavelength; the factor for the path's throughput is that
 * wavelength's weight W at the path's first such vertex, 1 elsewhere. */
inline float3 path_disperse(const SceneData* s, SampleSource* ss, SurfaceHit* sh, int* dispersed) {
#ifdef SL_FEATURE_DISPERSION
  const __global Material* m = &s->mats[sh->material];
  if (!(m->flags & SL_MAT_DISPERSIVE)) return (float3)(1.0f);
  float nm;
  int bin = sl_spectrum_sample(sample_1d(ss, SL_STREAM_CONNECT, wavelength_dim()), &nm);
  bsdf_set_ior(&sh->bsdf, m, sl_dispersion_ior(m->ior, m->dispersion, nm));
  if (*dispersed) return (float3)(1.0f);
  *dispersed = 1;
  return (float3)(sl_spectrum_weight[3 * bin], sl_spectrum_weight[3 * bin + 1], sl_spectrum_weight[3 * bin + 2]);
#else
  return (float3)(1.0f);
#endif
}

#endif
