// What the loader's test files share (tests/unit/test_scene_loader.cpp,
// test_loader_files.cpp, test_loader_malformed.cpp): the shared scenes' folder, warning
// and material lookups, and the one-line-error check.
#pragma once

#include <selmlt/scene.h>

#include "mini_gltf.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <string>

namespace selmlt {
namespace {

using test::SharedDir;
using test::TempDir;
using test::MiniGltf;
using test::Png;
using test::PngUri;
using test::Quad;
using test::Write;
using test::Glb;

inline std::string Scenes() { return SharedDir() + "/scenes/"; }

inline bool HasWarning(const Scene& s, const std::string& needle) {
  for (const auto& w : s.warnings)
    if (w.find(needle) != std::string::npos) return true;
  return false;
}

inline std::string AllWarnings(const Scene& s) {
  std::string out;
  for (const auto& w : s.warnings) out += w + "\n";
  return out;
}

inline int FindMaterial(const Scene& s, const std::string& name) {
  for (size_t i = 0; i < s.material_names.size(); ++i)
    if (s.material_names[i] == name) return int(i);
  return -1;
}

// Loading `path` must fail with a one-line message that starts with the path and
// contains `needle`.
inline void ExpectError(const std::string& path, const std::string& needle, LoadOptions opt = {}) {
  try {
    Scene s = LoadScene(path, opt);
    ADD_FAILURE() << path << ": loaded, expected an error containing '" << needle << "'";
  } catch (const SceneError& e) {
    std::string m = e.what();
    EXPECT_EQ(m.rfind(path + ": ", 0), 0u) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    EXPECT_NE(m.find(needle), std::string::npos) << "message: " << m;
  }
}

}  // namespace
}  // namespace selmlt
