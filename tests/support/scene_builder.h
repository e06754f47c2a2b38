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

}  // namespace selmlt::test
