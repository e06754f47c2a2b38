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

}  // namespace selmlt::test
