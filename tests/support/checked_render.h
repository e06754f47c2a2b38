// One render of a scene file for the convergence tests, with the checks every render
// must pass whatever the method: no non-finite sum reached the film, no MMLT chain holds
// a non-finite or negative state, every pixel of every layer (the selective method's two
// indirect terms too) is finite and >= 0, and a mask's alpha lies in (0, 1].
#pragma once

#include <selmlt/render.h>
#include <selmlt/scene.h>

#include <functional>
#include <string>

namespace selmlt::test {

// `edit`, if given, changes the loaded scene (e.g. adds lights) before it renders.
using SceneEdit = std::function<void(Scene&)>;

RenderResult CheckedRender(const std::string& path, int size, const RenderSettings& settings,
                           const SceneEdit& edit = nullptr);

}  // namespace selmlt::test
