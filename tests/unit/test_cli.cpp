// The command line end to end: what a user sees for good and bad input.
#include <gtest/gtest.h>

#include <selmlt/image.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/wait.h>

#include "test_support.h"

using namespace selmlt;
namespace fs = std::filesystem;

namespace {
using test::CliRun;
CliRun Selmlt(const std::string& args) { return test::RunSelmlt(args); }

std::string CornellBox() { return test::SourceDir() + "/scenes/cornell-box/cornell-box.gltf"; }
}  // namespace

TEST(Cli, RendersTheDefaultSceneToExrLayersAndPng) {
  std::string dir = test::TempDir();
  CliRun r = Selmlt("render " + CornellBox() + " -o " + dir + "/a.exr --png " + dir + "/a.png --spp 2 --width 32 --height 24");
  ASSERT_EQ(r.code, 0) << r.err;
  Image img = ReadImage(dir + "/a.exr"), d = ReadImage(dir + "/a.exr", "direct"), i = ReadImage(dir + "/a.exr", "indirect");
  ASSERT_EQ(img.width, 32);
  ASSERT_EQ(img.height, 24);
  // The layers sum to the image.
  double sum = 0;
  for (size_t k = 0; k < img.data.size(); ++k) {
    EXPECT_NEAR(img.data[k], d.data[k] + i.data[k], 1e-5f * (1 + img.data[k]));
    sum += img.data[k];
  }
  EXPECT_GT(sum, 0);
  EXPECT_TRUE(fs::exists(dir + "/a.png"));
  EXPECT_NE(r.err.find("M paths/s"), std::string::npos) << r.err;
}

// Every method writes both layers, and they sum to the image; light tracing says how
// many pixels it cannot reach on a scene with a glass sphere and a mirror sphere.
TEST(Cli, EveryMethodWritesLayersThatSumToTheImage) {
  std::string dir = test::TempDir();
  const std::string spheres = test::SharedDir() + "/scenes/conv-CornellBox-Sphere/CornellBox-Sphere.gltf";
  for (std::string method : {"pt", "lt", "ibpt", "mmlt", "mis", "selective"}) {
    const char* budget = method == "mmlt" || method == "mis" ? " --mutations-per-pixel 4"
                         : method == "selective"             ? " --spp 4 --mask-spp 2 --mutations-per-pixel 4"
                                                             : " --spp 2";
    CliRun r = Selmlt("render " + spheres + " -o " + dir + "/" + method + ".exr --method " + method + budget +
                      " --width 32 --height 32");
    ASSERT_EQ(r.code, 0) << method << ": " << r.err;
    std::string f = dir + "/" + method + ".exr";
    Image img = ReadImage(f), d = ReadImage(f, "direct"), i = ReadImage(f, "indirect");
    double sd = 0, si = 0;
    for (size_t k = 0; k < img.data.size(); ++k) {
      EXPECT_NEAR(img.data[k], d.data[k] + i.data[k], 1e-5f * (1 + img.data[k])) << method;
      sd += d.data[k];
      si += i.data[k];
    }
    EXPECT_GT(sd, 0) << method;
    EXPECT_GT(si, 0) << method;
    EXPECT_EQ(r.err.find("light tracing cannot reach them") != std::string::npos, method == "lt") << method << ": "
                                                                                                    << r.err;
  }
  CliRun bad = Selmlt("render " + spheres + " -o " + dir + "/x.exr --method bdpt --spp 1");
  EXPECT_EQ(bad.code, 2);
  EXPECT_FALSE(fs::exists(dir + "/x.exr"));
}

// The default bootstrap fits the render (src/render/mmlt_chains.cpp): 100 paths per chain
// (at least 100,000) for a large render, no more than the render's mutations for a small
// one, never fewer than 256 per path length; --bootstrap N is taken as given. Lengths
// 1..8 (--max-depth 7), so counts are rounded up to multiples of 8.
TEST(Cli, MmltBootstrapFitsTheRender) {
  std::string dir = test::TempDir();
  const std::string box = CornellBox();
  struct Case {
    const char* args;
    const char* paths;
  };
  for (const Case& c : {Case{"--width 16 --height 16 --mutations-per-pixel 1", "bootstrap of 2048 paths"},
                        Case{"--width 64 --height 64 --mutations-per-pixel 4", "bootstrap of 16384 paths"},
                        Case{"--width 64 --height 64 --mutations-per-pixel 64 --chains 1024", "bootstrap of 102400 paths"},
                        Case{"--width 16 --height 16 --mutations-per-pixel 1 --bootstrap 3000", "bootstrap of 3000 paths"}}) {
    CliRun r = Selmlt("render " + box + " -o " + dir + "/m.exr --method mmlt --max-depth 7 --no-progress " + c.args);
    ASSERT_EQ(r.code, 0) << c.args << ": " << r.err;
    EXPECT_NE(r.err.find(c.paths), std::string::npos) << c.args << ": want " << c.paths << " in: " << r.err;
  }
  // The selective method sizes its bootstrap by its own budget the same way: 32x32 pixels
  // x 4 mutations = 4096 paths, over lengths 3..8 (the direct ones are left to the OMC
  // method): 4098, the next multiple of 6. (At 8 spp the Cornell box's mask is about
  // half hard, so MMLT runs.)
  CliRun r = Selmlt("render " + box + " -o " + dir + "/s.exr --method selective --max-depth 7 --no-progress "
                    "--width 32 --height 32 --spp 8 --mask-spp 4 --mutations-per-pixel 4");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("bootstrap of 4098 paths"), std::string::npos) << r.err;
}

// MMLT's options, its statistics line, and its refusals: an importance image of the wrong
// size or with values outside (0, 1], options of MMLT given to another method, --spp.
TEST(Cli, MmltOptionsStatisticsAndImportance) {
  std::string dir = test::TempDir();
  const std::string box = CornellBox();
  CliRun r = Selmlt("render " + box + " -o " + dir + "/m.exr --method mmlt --mutations-per-pixel 8 --chains 512 "
                    "--large-step 0.5 --bootstrap 20000 --width 32 --height 32");
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* want : {"mmlt: b = ", "bootstrap of 20020 paths", " chains;", "mutations/px", "M mutations/s", "acceptance: large steps",
                           "small steps", "longest run of rejections"})
    EXPECT_NE(r.err.find(want), std::string::npos) << want << " missing from: " << r.err;
  // An importance image: ones on the left half, 0.5 on the right.
  Image alpha(32, 32, 1);
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) alpha.data[y * 32 + x] = x < 16 ? 1.0f : 0.5f;
  WriteExr(dir + "/alpha.exr", {{"", alpha, {"Y"}}}, {});
  r = Selmlt("render " + box + " -o " + dir + "/a.exr --method mmlt --mutations-per-pixel 4 --width 32 --height 32 "
             "--importance " + dir + "/alpha.exr");
  EXPECT_EQ(r.code, 0) << r.err;
  r = Selmlt("render " + box + " -o " + dir + "/b.exr --method mmlt --mutations-per-pixel 4 --width 16 --height 16 "
             "--importance " + dir + "/alpha.exr");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("alpha.exr: importance is 32x32, the render 16x16"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/b.exr"));
  alpha.data[5] = 0.0f;
  WriteExr(dir + "/zero.exr", {{"", alpha, {"Y"}}}, {});
  r = Selmlt("render " + box + " -o " + dir + "/c.exr --method mmlt --mutations-per-pixel 4 --width 32 --height 32 "
             "--importance " + dir + "/zero.exr");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("zero.exr: importance must lie in (0, 1]; pixel (5, 0)"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/c.exr"));
  r = Selmlt("render " + box + " -o " + dir + "/d.exr --method pt --mutations-per-pixel 4");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--mutations-per-pixel applies to --method mmlt, mis and selective only"), std::string::npos)
      << r.err;
  r = Selmlt("render " + box + " -o " + dir + "/d.exr --method selective --importance " + dir + "/alpha.exr");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--importance applies to --method mmlt only"), std::string::npos) << r.err;
  r = Selmlt("render " + box + " -o " + dir + "/e.exr --method mmlt --spp 4");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--spp does not apply to --method mmlt"), std::string::npos) << r.err;
  r = Selmlt("render " + box + " -o " + dir + "/f.exr --method mmlt --mmlt-light some");
  EXPECT_EQ(r.code, 2);
}

// The selective method's outputs (every stage of the mask as a layer, the composite's two
// indirect terms, the mask picture), its decision line, and its refusals.
TEST(Cli, SelectiveLayersMaskPictureAndRefusals) {
  std::string dir = test::TempDir();
  const std::string spheres = test::SharedDir() + "/scenes/conv-CornellBox-Sphere/CornellBox-Sphere.gltf";
  const std::string base = "render " + spheres + " --width 32 --height 32 --method selective --spp 8 --mask-spp 4 "
                           "--mutations-per-pixel 8 ";
  CliRun r = Selmlt(base + "-o " + dir + "/s.exr --png " + dir + "/s.png --mask-png " + dir + "/m.png --median 5 "
                    "--eps 0.2 --threshold 0.4 --tau 0.01 --connectivity 8 --composite binary --mcmc-share 0.3 "
                    "--override rightSphere=mcmc --override leftWall=omc");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("selective: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("% of pixels are hard"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::exists(dir + "/s.png"));
  EXPECT_TRUE(fs::exists(dir + "/m.png"));
  const std::string f = dir + "/s.exr";
  Image img = ReadImage(f), d = ReadImage(f, "direct"), i = ReadImage(f, "indirect");
  Image io = ReadImage(f, "indirect_omc"), im = ReadImage(f, "indirect_mcmc");
  for (size_t k = 0; k < img.data.size(); ++k) {
    EXPECT_NEAR(img.data[k], d.data[k] + i.data[k], 1e-5f * (1 + img.data[k]));
    EXPECT_NEAR(i.data[k], io.data[k] + im.data[k], 1e-5f * (1 + i.data[k]));
  }
  // The alpha layer: eps (0.2) or 1, and 1 on the right sphere (overridden).
  Image alpha = ReadImage(f, "alpha");
  ASSERT_EQ(alpha.width, 32);
  size_t hard = 0;
  for (float a : alpha.data) {
    EXPECT_TRUE(a == 1.0f || std::fabs(a - 0.2f) < 1e-6f) << a;
    hard += a == 1.0f;
  }
  EXPECT_GT(hard, 0u);
  for (const char* layer : {"noise", "region_noise", "regions"}) EXPECT_EQ(ReadImage(f, layer).width, 32) << layer;

  // Refusals: selective options for another method, an override naming nothing, a bad
  // value; nothing written.
  r = Selmlt("render " + spheres + " -o " + dir + "/x.exr --method ibpt --spp 1 --omc lt");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--omc applies to --method selective only"), std::string::npos) << r.err;
  r = Selmlt(base + "-o " + dir + "/y.exr --override teapot=mcmc");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--override teapot: no object, mesh or material of that name"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/y.exr"));
  r = Selmlt(base + "-o " + dir + "/z.exr --override rightSphere=maybe");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("must be 'mcmc' or 'omc'"), std::string::npos) << r.err;
  r = Selmlt(base + "-o " + dir + "/z.exr --median 4");
  EXPECT_EQ(r.code, 2);
  r = Selmlt(base + "-o " + dir + "/z.exr --mcmc-share 1.5");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("or auto"), std::string::npos) << r.err;
  r = Selmlt("render " + spheres + " -o " + dir + "/z.exr --method selective --spp 4 --mask-spp 16");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("must be at least --mask-spp"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/z.exr"));
}

// --lambertian-omc: the Cornell box is all Lambertian, so with it no pixel is hard and MMLT
// is not run; without it the mask finds hard pixels there (light tracing's noise at 4 spp).
TEST(Cli, SelectiveLambertianRegionsToOmc) {
  std::string dir = test::TempDir();
  const std::string base = "render " + CornellBox() + " -o " + dir + "/l.exr --width 32 --height 32 --method "
                           "selective --spp 8 --mask-spp 4 --omc lt";
  CliRun r = Selmlt(base + " --lambertian-omc");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("no hard pixel in the mask"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("mmlt: b ="), std::string::npos) << r.err;
  r = Selmlt(base);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("% of pixels are hard"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("mmlt: b ="), std::string::npos) << r.err;
}

// --mcmc-share auto under a time budget: the split moves from its start (0.5) to what the
// measured variances of the OMC and MMLT parts say, within [0.05, 0.95].
TEST(Cli, SelectiveAutomaticTimeSplit) {
  std::string dir = test::TempDir();
  const std::string spheres = test::SharedDir() + "/scenes/conv-CornellBox-Sphere/CornellBox-Sphere.gltf";
  // A small population and bootstrap, so that MMLT gets several passes of the 5 s even on
  // a loaded machine (the split needs two to measure its variance).
  CliRun r = Selmlt("render " + spheres + " -o " + dir + "/a.exr --width 32 --height 32 --method selective --time 5 "
                    "--mask-spp 4 --mcmc-share auto --chains 512 --bootstrap 20000");
  ASSERT_EQ(r.code, 0) << r.err;
  size_t at = r.err.find("share ");
  ASSERT_NE(at, std::string::npos) << r.err;
  double share = std::atof(r.err.c_str() + at + 6);
  EXPECT_NE(r.err.find(" auto)"), std::string::npos) << r.err;
  EXPECT_GE(share, 0.05);
  EXPECT_LE(share, 0.95);
  EXPECT_GT(std::fabs(share - 0.5), 1e-3) << "the automatic split never moved: " << r.err;
}

TEST(Cli, UnwritableOutputFailsBeforeAnyWork) {
  std::string dir = test::TempDir();
  CliRun r = Selmlt("render " + CornellBox() + " -o " + dir + "/no/such/dir/a.exr --spp 1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(dir + "/no/such/dir/a.exr"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("paths/s"), std::string::npos) << "no render should have started: " << r.err;
}

TEST(Cli, BadSceneIsOneLineNamingTheFile) {
  std::string dir = test::TempDir();
  {
    std::ofstream f(dir + "/bad.gltf");
    f << "{ not json";
  }
  CliRun r = Selmlt("render " + dir + "/bad.gltf -o " + dir + "/out.exr");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(dir + "/bad.gltf"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/out.exr"));
  // Nothing half-written: no temporary files either.
  for (auto& e : fs::directory_iterator(dir)) EXPECT_NE(e.path().extension(), ".exr") << e.path();
  CliRun missing = Selmlt("info " + dir + "/missing.glb");
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.err.find("missing.glb"), std::string::npos) << missing.err;
}

TEST(Cli, BadOptionsAreRefused) {
  std::string dir = test::TempDir();
  EXPECT_EQ(Selmlt("render " + CornellBox() + " -o " + dir + "/a.exr --spp 0").code, 2);
  EXPECT_EQ(Selmlt("render " + CornellBox() + " -o " + dir + "/a.exr --width -5").code, 2);
  EXPECT_EQ(Selmlt("render " + CornellBox() + " -o " + dir + "/a.exr --method nope").code, 2);
  CliRun dev = Selmlt("render " + CornellBox() + " -o " + dir + "/a.exr --device no-such-device");
  EXPECT_EQ(dev.code, 1);
  EXPECT_NE(dev.err.find("no-such-device"), std::string::npos) << dev.err;
  EXPECT_FALSE(fs::exists(dir + "/a.exr"));
}

TEST(Cli, HelpDevicesInfoCompare) {
  EXPECT_EQ(Selmlt("--help").code, 0);
  EXPECT_EQ(Selmlt("render --help").code, 0);
  EXPECT_EQ(Selmlt("devices").code, 0);
  EXPECT_EQ(Selmlt("info " + CornellBox()).code, 0);
  std::string ref = test::SharedDir() + "/refs/cornell-box-tungsten-128.exr";
  EXPECT_EQ(Selmlt("compare " + ref + " " + ref + " --block 4").code, 0);
}
