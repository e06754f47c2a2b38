// Scenes built in code for tests with analytic answers (furnaces).
#pragma once

#include <selmlt/scene.h>

namespace selmlt::test {

// A closed cube [-1,1]^3 seen from its centre; every face is Lambertian with `albedo`
// and emits `emission` towards the inside. Radiance everywhere inside is
// emission * (1 + a + ... + a^D) for max depth D.
Scene MakeFurnaceBox(float albedo, float emission, int width = 32, int height = 32);

// A Lambertian sphere of `albedo` (radius 1, at the origin, `rings` x 2 rings segments)
// under a uniform white environment (radiance 1), seen from (0,0,4). A convex object
// cannot see itself: it reflects radiance `albedo` everywhere; the background is 1.
Scene MakeEnvironmentSphere(float albedo, int width = 48, int height = 48, int rings = 48);

// A Lambertian square of `albedo` (side 2, centred at the origin) facing +Y (`facing_x`
// false) or +X, and nothing else: no light (a test adds its environment). The camera
// looks at its centre along its normal from 3 away and sees only the square.
Scene MakeOpenPlane(float albedo, bool facing_x, int width = 32, int height = 32);

// Adds to s a closed cube of thin-walled smooth glass (transmission 1, base colour `tint`,
// index of refraction `ior`) of half size `half` around `center`, a point light of `intensity` (per channel) at its
// centre and a one-sided emissive square of side `half` and radiance `emission` under its
// lid, facing down: a lantern whose light leaves only through thin walls. 0 leaves a light
// out. Sets the features it needs and finalises the lights.
void AddThinGlassLantern(Scene& s, const float center[3], float half, const float tint[3], float ior, float intensity,
                         float emission);

// A slab of smooth glass (n_d 1.5, `dispersion` as KHR_materials_dispersion's; no
// absorption) between a camera and the edge of an emitter: the camera at the origin looks
// along -Z (tan_half_x 0.025); the slab's faces have normals +-n, n = (sin t, 0, cos t) for
// t = `theta`, the front one through (0, 0, front_z), the back one `thickness` behind it;
// the emitter (radiance 1, facing +Z) at z = emitter_z covers x < edge_x, so that without
// dispersion the lateral shift of the rays through the slab puts its edge at the image's
// middle column. Nothing else: the image is 1 where a pixel's ray, refracted twice, lands
// on the emitter, else 0 (and weak internal reflections).
struct DispersionSlab {
  float theta = 1.0471976f;  // 60 degrees
  float thickness = 2;
  float front_z = -5;
  float emitter_z = -10;
  float edge_x = 0;  // set by MakeDispersionSlab
  float ior = 1.5f;
  float tan_half_x = 0.025f;
};
Scene MakeDispersionSlab(float dispersion, int width, int height, DispersionSlab* geometry);

// Gives every transmissive volume material of s (not thin-walled) KHR_materials_dispersion's
// `dispersion` (20 / Abbe number), as the loader would, and the feature.
void MakeGlassDispersive(Scene& s, float dispersion);

}  // namespace selmlt::test
