// One render of a scene file for the convergence tests, with the checks every render
// must pass whatever the method: no non-finite sum reached the film, no MMLT chain holds
// a non-finite or negative state, every pixel of every layer (the selective method's two
// indirect terms too) is finite and >= 0, and a mask's alpha lies in (0, 1].
//
// Renders are shared through files by the test processes of one ctest run (ctest starts
// every test in its own process): a render whose image its settings fix (a sample budget;
// MMLT, mis and selective with a fixed pass_size) is made once and read back by every
// other test that asks for it, bit for bit. The checks above run on every read.
#pragma once

#include <selmlt/render.h>
#include <selmlt/scene.h>

#include <functional>
#include <string>

namespace selmlt::test {

// `edit`, if given, changes the loaded scene (e.g. adds lights) before it renders;
// `edit_key` names what it does for the shared renders (an edit without a key: never shared).
using SceneEdit = std::function<void(Scene&)>;

RenderResult CheckedRender(const std::string& path, int size, const RenderSettings& settings,
                           const SceneEdit& edit = nullptr, const std::string& edit_key = "");

// A folder shared by the test processes of this ctest run (those of one parent process),
// "" when sharing is off (SELMLT_TEST_CACHE=0, or no parent but init). Folders of runs
// that ended are removed.
std::string RunSharedDir();

// `RunSharedDir()/name`, made once per run by `make(folder)` (into a fresh folder, then
// renamed into place, so no process sees a half-made one); others wait on a lock file
// for the one that makes it. Without sharing, a fresh folder of this process.
std::string SharedFolder(const std::string& name, const std::function<void(const std::string&)>& make);

}  // namespace selmlt::test
