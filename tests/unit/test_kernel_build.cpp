// Every kernel program compiles in its leanest and its fullest feature variant, and a
// build failure is reported with the log's first error and where the log went.
#include <gtest/gtest.h>

#include <selmlt/scene.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "cl/program.h"
#include "test_support.h"

using namespace selmlt;

namespace {
const char* kAllFeatures =
    "-DSL_FEATURE_TEXTURES -DSL_FEATURE_NORMAL_MAPS -DSL_FEATURE_TRANSMISSION -DSL_FEATURE_VOLUME "
    "-DSL_FEATURE_CLEARCOAT -DSL_FEATURE_PUNCTUAL_LIGHTS -DSL_FEATURE_ALPHA_MASK -DSL_FEATURE_ENVIRONMENT "
    "-DSL_FEATURE_SPECULAR -DSL_FEATURE_METAL -DSL_FEATURE_THIN_SHADES -DSL_FEATURE_ENV_MAP -DSL_FEATURE_ANISOTROPY "
    "-DSL_FEATURE_SHEEN -DSL_FEATURE_DISPERSION";
// Whether a variant compiles is the front end's answer; without LLVM's optimiser a cold build of pt.cl takes 3.2 s of CPU, not 7.2.
const std::string kNoOpt = "-cl-opt-disable";
}

class KernelBuild : public ::testing::TestWithParam<const char*> {};

TEST_P(KernelBuild, CompilesWithNoFeaturesAndAllFeatures) {
  setenv("SELMLT_CACHE_DIR", test::TempDir().c_str(), 1);
  DeviceContext dc(ChooseDevice(""));
  // No define is the hash source; renders build Sobol (the default) or hash, tests the array.
  for (std::string opts : {kNoOpt, kAllFeatures + (" -DSL_SOURCE_SOBOL " + kNoOpt), kAllFeatures + (" -DSL_SOURCE_ARRAY " + kNoOpt)}) {
    EXPECT_NO_THROW({
      try {
        BuildProgram(dc, GetParam(), opts);
      } catch (const DeviceError& e) {
        ADD_FAILURE() << e.what();
        throw;
      }
    }) << GetParam() << " with " << opts;
  }
  unsetenv("SELMLT_CACHE_DIR");
}

INSTANTIATE_TEST_SUITE_P(Programs, KernelBuild, ::testing::Values("pt.cl", "lt.cl", "ibpt.cl", "film/gbuffer.cl",
                                                             "tests/compile_all.cl"));

TEST(KernelBuildCache, SecondBuildComesFromTheCache) {
  std::string dir = test::TempDir();
  setenv("SELMLT_CACHE_DIR", dir.c_str(), 1);
  DeviceContext dc(ChooseDevice(""));
  ProgramBuildStats a, b;
  BuildProgram(dc, "film/gbuffer.cl", kNoOpt, &a);
  BuildProgram(dc, "film/gbuffer.cl", kNoOpt, &b);
  EXPECT_FALSE(a.from_cache);
  EXPECT_TRUE(b.from_cache);
  EXPECT_EQ(a.cache_file, b.cache_file);
  EXPECT_TRUE(std::filesystem::exists(a.cache_file));
  // Other options are another program (KernelBuild's variants, so PoCL's cache has them for whichever runs second).
  ProgramBuildStats c;
  BuildProgram(dc, "film/gbuffer.cl", kAllFeatures + (" " + kNoOpt), &c);
  EXPECT_FALSE(c.from_cache);
  EXPECT_NE(c.cache_file, a.cache_file);
  unsetenv("SELMLT_CACHE_DIR");
}

TEST(KernelBuildCache, BuildFailureNamesTheFirstErrorAndTheLog) {
  setenv("SELMLT_CACHE_DIR", test::TempDir().c_str(), 1);
  // SELMLT_KERNEL_DIR overrides embedded files one by one: a broken pt.cl there.
  std::string dir = test::TempDir();
  {
    std::ofstream f(dir + "/pt.cl");
    f << "#include \"common/prelude.h\"\n__kernel void pt_render(__global float* x) { x[0] = undefined_name; }\n";
  }
  setenv("SELMLT_KERNEL_DIR", dir.c_str(), 1);
  DeviceContext dc(ChooseDevice(""));
  try {
    BuildProgram(dc, "pt.cl", "");
    unsetenv("SELMLT_KERNEL_DIR");
    FAIL() << "the build should fail";
  } catch (const DeviceError& e) {
    std::string m = e.what();
    EXPECT_NE(m.find("error"), std::string::npos) << m;
    EXPECT_NE(m.find("full log: "), std::string::npos) << m;
    std::string log = m.substr(m.find("full log: ") + 10);
    log.pop_back();  // ')'
    EXPECT_TRUE(std::filesystem::exists(log)) << log;
    EXPECT_NE(m.find("undefined_name"), std::string::npos) << m;
  }
  unsetenv("SELMLT_KERNEL_DIR");
  unsetenv("SELMLT_CACHE_DIR");
}
