// Device faults and interruptions (issue 6): no OpenCL device, a kernel that fails to
// build, an allocation or a launch that fails (injected at every site in turn through
// SELMLT_FAULT), SIGINT and SIGTERM mid-render, periodic checkpoints, and launches
// bounded in length for GPU display watchdogs.
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <selmlt/image.h>
#include <selmlt/render.h>
#include <selmlt/scene.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>

#include <signal.h>

#include "cl/device_calls.h"
#include "test_support.h"

using namespace selmlt;
namespace fs = std::filesystem;

namespace {

std::string CornellBox() { return test::SourceDir() + "/scenes/cornell-box/cornell-box.gltf"; }

int ErrorLines(const std::string& err) {
  int n = 0;
  std::istringstream in(err);
  for (std::string line; std::getline(in, line);)
    if (line.rfind("error:", 0) == 0) ++n;
  return n;
}

// No image and no temporary file of one in `dir`.
void ExpectNoImages(const std::string& dir, const std::string& context) {
  for (auto& e : fs::directory_iterator(dir)) {
    std::string name = e.path().filename().string();
    EXPECT_EQ(name.find(".exr"), std::string::npos) << context << ": " << name;
    EXPECT_EQ(name.find(".png"), std::string::npos) << context << ": " << name;
  }
}

// The largest |a - b| / (|b| + floor) over every pixel's channels, and where it is.
struct Worst {
  double rel = 0;
  size_t at = 0;
};
Worst WorstRelative(const Image& a, const Image& b, double floor) {
  Worst w;
  for (size_t i = 0; i < a.data.size() && i < b.data.size(); ++i) {
    const double r = std::abs(double(a.data[i]) - b.data[i]) / (std::abs(double(b.data[i])) + floor);
    if (r > w.rel) w = {r, i};
  }
  return w;
}

}  // namespace

TEST(Faults, NoOpenClDeviceIsOneLineAndNoOutput) {
  std::string dir = test::TempDir();
  fs::create_directory(dir + "/no-vendors");
  // The ICD loader reads its drivers from OCL_ICD_VENDORS: an empty folder is a machine
  // with no OpenCL driver installed.
  std::string env = "OCL_ICD_VENDORS=" + dir + "/no-vendors";
  test::CliRun r = test::RunSelmlt("render " + CornellBox() + " -o " + dir + "/a.exr --png " + dir + "/a.png --spp 1", env);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("no OpenCL device"), std::string::npos) << r.err;
  EXPECT_EQ(ErrorLines(r.err), 1) << r.err;
  ExpectNoImages(dir, "no device");
  test::CliRun d = test::RunSelmlt("devices", env);
  EXPECT_EQ(d.code, 1) << d.err;
  EXPECT_NE(d.err.find("no OpenCL device"), std::string::npos) << d.err;
}

TEST(Faults, KernelThatFailsToBuildNamesTheFileAndWritesNothing) {
  std::string dir = test::TempDir();
  // A copy of the kernel sources with an error in the path tracer, read through the
  // development knob SELMLT_KERNEL_DIR; an empty program cache so nothing is reused.
  fs::create_directories(dir + "/src");
  fs::copy(test::SourceDir() + "/kernels", dir + "/src/kernels", fs::copy_options::recursive);
  fs::copy(test::SourceDir() + "/include", dir + "/src/include", fs::copy_options::recursive);
  {
    std::ofstream f(dir + "/src/kernels/pt.cl", std::ios::app);
    f << "\nkernel void broken(global float* x) { x[0] = undeclared_name; }\n";
  }
  fs::create_directory(dir + "/out");
  std::string env = "SELMLT_KERNEL_DIR=" + dir + "/src/kernels SELMLT_CACHE_DIR=" + dir + "/cache";
  test::CliRun r = test::RunSelmlt("render " + CornellBox() + " -o " + dir + "/out/a.exr --method pt --spp 1 --width 16 --height 16", env);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(ErrorLines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("pt.cl"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("undeclared_name"), std::string::npos) << "the compiler's first error: " << r.err;
  ExpectNoImages(dir + "/out", "build failure");
  // The same sources unbroken build and render: the failure was the injected error.
  fs::copy(test::SourceDir() + "/kernels/pt.cl", dir + "/src/kernels/pt.cl", fs::copy_options::overwrite_existing);
  EXPECT_EQ(test::RunSelmlt("render " + CornellBox() + " -o " + dir + "/out/a.exr --spp 1 --width 16 --height 16", env).code, 0);
}

namespace {

// Every allocation (then every launch) of a render made to fail in turn, until the
// render outlives the injection: each must end with exit code 1, one error line saying
// what was being done and the driver's error, and no image. Returns the number of sites
// that failed cleanly.
int SweepFaultSites(const std::string& site, const std::string& method_args, const std::string& what,
                    const std::string& code_name, int max_sites) {
  std::string dir = test::TempDir();
  std::string args = "render " + CornellBox() + " -o " + dir + "/a.exr --png " + dir + "/a.png --width 24 --height 24 " +
                     method_args;
  int n = 1;
  for (; n <= max_sites; ++n) {
    test::CliRun r = test::RunSelmlt(args, "SELMLT_FAULT=" + site + ":" + std::to_string(n));
    if (r.code == 0) break;
    std::string ctx = method_args + ", " + site + ":" + std::to_string(n);
    EXPECT_EQ(r.code, 1) << ctx << "\n" << r.err;
    EXPECT_EQ(ErrorLines(r.err), 1) << ctx << "\n" << r.err;
    EXPECT_NE(r.err.find(what), std::string::npos) << ctx << "\n" << r.err;
    EXPECT_NE(r.err.find(code_name), std::string::npos) << ctx << "\n" << r.err;
    ExpectNoImages(dir, ctx);
    if (::testing::Test::HasFailure()) break;
  }
  return n - 1;
}

// The selective method allocates everything the others do (scene, film with camera,
// splat and G-buffer layers, the mask's importance, MMLT's bootstrap and chains): with
// the paper's mask, which makes pixels of this scene hard (the variance rule leaves it to
// IBPT, and then no MMLT buffer is made).
const char* kSelective = "--method selective --spp 20 --mask-spp 16 --mutations-per-pixel 2 --mask paper";

}  // namespace

TEST(Faults, EveryAllocationFailureIsReported) {
  int sites = SweepFaultSites("alloc", kSelective, "allocating", "CL_MEM_OBJECT_ALLOCATION_FAILURE", 60);
  EXPECT_LT(sites, 60) << "the render never got past the injected allocation failures";
  // Scene 10, film 5, importance 1, bootstrap 1, chains 2, normalisation 3 (27 when written).
  EXPECT_GE(sites, 20) << "fewer allocation sites than the render has: injection not reached";
}

TEST(Faults, EveryLaunchFailureIsReported) {
  // G-buffer, sample passes; MMLT's bootstrap, start and mutation launches; selective: all.
  EXPECT_GE(SweepFaultSites("launch", "--method pt --spp 2", "running", "CL_OUT_OF_RESOURCES", 20), 2);
  EXPECT_GE(SweepFaultSites("launch", "--method mmlt --mutations-per-pixel 2 --bootstrap 2000", "running",
                            "CL_OUT_OF_RESOURCES", 20), 3);
  EXPECT_GE(SweepFaultSites("launch", kSelective, "running", "CL_OUT_OF_RESOURCES", 40), 5);
}

TEST(Faults, SigintAndSigtermWriteTheImageSoFarWithItsSampleCount) {
  for (int sig : {SIGINT, SIGTERM}) {
    const std::string name = sig == SIGINT ? "SIGINT" : "SIGTERM";
    std::string dir = test::TempDir();
    // Checkpoints every 0.2 s: the file exists only once a pass is in the film, so the
    // signal comes mid-render with samples taken, however slow the machine. The default
    // method with its OMC method named: --omc auto's choice under --time is timed.
    test::BackgroundSelmlt bg("render " + CornellBox() + " -o " + dir + "/i.exr --time 600 --checkpoint 0.2 " +
                              "--width 32 --height 32 --no-progress --omc ibpt");
    ASSERT_TRUE(bg.WaitForFile(dir + "/i.exr")) << name << "\n" << bg.Stderr();
    bg.Signal(sig);
    test::CliRun r = bg.Wait();
    EXPECT_EQ(r.code, 128 + sig) << name << "\n" << r.err;
    ASSERT_TRUE(fs::exists(dir + "/i.exr")) << r.err;
    EXPECT_NE(r.err.find("interrupted"), std::string::npos) << r.err;
    EXPECT_EQ(test::HeaderAttribute(dir + "/i.exr", "selmlt:interrupted"), "yes") << name;
    long spp = std::atol(test::HeaderAttribute(dir + "/i.exr", "selmlt:spp").c_str());
    ASSERT_GT(spp, 0) << name;
    // The image is the mean of samples 0 .. spp-1: a render of exactly that many samples
    // at the same seed has the same sample indices, so the same pixels up to float sums
    // in another order (other passes).
    std::string ref = dir + "/ref.exr";
    ASSERT_EQ(test::RunSelmlt("render " + CornellBox() + " -o " + ref + " --spp " + std::to_string(spp) +
                              " --width 32 --height 32 --no-progress --omc ibpt").code, 0);
    Image img = ReadImage(dir + "/i.exr"), rimg = ReadImage(ref);
    ASSERT_EQ(img.data.size(), rimg.data.size());
    const Worst w = WorstRelative(img, rimg, 1e-3);
    std::printf("%s: %ld spp, largest relative pixel difference to --spp %ld: %.2e\n", name.c_str(), spp, spp, w.rel);
    // Measured 2.6e-7 to 4.0e-7 in 10 runs (float rounding); a reference of one sample more or fewer: 0.17 to 0.29.
    EXPECT_LT(w.rel, 1e-5) << name << ": " << spp << " spp, value " << w.at;
  }
}

TEST(Faults, CheckpointsAreWrittenWhileRenderingAndAreWholeFiles) {
  std::string dir = test::TempDir();
  // 0.2 s checkpoints in a long render: each is a complete image, marked not interrupted,
  // with the samples so far; a later one holds more; then SIGTERM ends it.
  const std::string out = dir + "/c.exr";
  test::BackgroundSelmlt bg("render " + CornellBox() + " -o " + out +
                            " --time 600 --checkpoint 0.2 --width 32 --height 32 --no-progress");
  ASSERT_TRUE(bg.WaitForFile(out)) << bg.Stderr();
  const std::string snap1 = dir + "/snapshot1.exr", snap2 = dir + "/snapshot2.exr";
  fs::copy_file(out, snap1);
  const long spp1 = std::atol(test::HeaderAttribute(snap1, "selmlt:spp").c_str());
  // The next checkpoint: the file replaced by one with more samples (generous limit).
  long spp2 = spp1;
  for (auto t0 = std::chrono::steady_clock::now();
       spp2 <= spp1 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(300);) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    fs::copy_file(out, snap2, fs::copy_options::overwrite_existing);
    spp2 = std::atol(test::HeaderAttribute(snap2, "selmlt:spp").c_str());
  }
  bg.Signal(SIGTERM);
  test::CliRun r = bg.Wait();
  EXPECT_EQ(r.code, 143) << r.err;
  EXPECT_GT(spp1, 0);
  EXPECT_GT(spp2, spp1) << "no second checkpoint";
  for (const std::string& snap : {snap1, snap2}) {
    Image im = ReadImage(snap);
    EXPECT_EQ(im.width, 32);
    double sum = 0;
    for (float v : im.data) {
      ASSERT_TRUE(std::isfinite(v)) << snap;
      sum += v;
    }
    EXPECT_GT(sum, 0) << snap;
    EXPECT_EQ(test::HeaderAttribute(snap, "selmlt:interrupted"), "no") << snap;
  }
  EXPECT_EQ(test::HeaderAttribute(out, "selmlt:interrupted"), "yes");
  EXPECT_GE(std::atol(test::HeaderAttribute(out, "selmlt:spp").c_str()), spp2);
  // Written beside the target and renamed: no temporary file is left.
  for (auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
}

TEST(Faults, AllocationOverTheDeviceLimitIsRefusedBeforeTheDriver) {
  DeviceContext dc(ChooseDevice(""));
  ASSERT_GT(dc.info.max_alloc, 0u);
  try {
    AllocateBuffer(dc, CL_MEM_READ_WRITE, dc.info.max_alloc + 1, "the test's buffer");
    FAIL() << "an allocation over CL_DEVICE_MAX_MEM_ALLOC_SIZE was accepted";
  } catch (const DeviceError& e) {
    std::string m = e.what();
    EXPECT_NE(m.find("the test's buffer"), std::string::npos) << m;
    EXPECT_NE(m.find("largest allocation"), std::string::npos) << m;
  }
  EXPECT_NO_THROW(AllocateBuffer(dc, CL_MEM_READ_WRITE, 1 << 20, "a small buffer"));
}

TEST(BoundedLaunches, NextChunkAimsAtTheTargetInWholeGroupsWithinAFactorOfTwo) {
  // 4096 items took 1 s against a 0.25 s target: halve (at most), in whole groups of 64.
  EXPECT_EQ(BoundedLaunches::NextChunk(4096, 1.0, 0.25, 64, 65536), 2048u);
  // Took 0.2 s against 0.25 s: 5120 items.
  EXPECT_EQ(BoundedLaunches::NextChunk(4096, 0.2, 0.25, 64, 65536), 5120u);
  // Far too fast: at most double, and never more than all the items.
  EXPECT_EQ(BoundedLaunches::NextChunk(4096, 1e-6, 0.25, 64, 65536), 8192u);
  EXPECT_EQ(BoundedLaunches::NextChunk(4096, 1e-6, 0.25, 64, 6000), 6000u);
  // Never below one work-group.
  EXPECT_EQ(BoundedLaunches::NextChunk(64, 10.0, 0.25, 64, 65536), 64u);
  EXPECT_EQ(BoundedLaunches::NextChunk(100, 0.0, 0.25, 64, 65536), 192u);
}

namespace {

// The launches BoundedLaunches::Run makes for `passes` runs over `items` work items
// when every launch takes longer than the target: each full-size launch halves the next.
long LaunchesWhenEveryLaunchIsTooLong(size_t items, size_t local, int passes) {
  items = (items + local - 1) / local * local;
  size_t chunk = items;
  long launches = 0;
  for (int p = 0; p < passes; ++p)
    for (size_t first = 0; first < items;) {
      const size_t n = std::min(chunk, items - first);
      ++launches;
      if (n == chunk) chunk = BoundedLaunches::NextChunk(chunk, 1.0, 1e-7, local, items);
      first += n;
    }
  return launches;
}

}  // namespace

// Launches cut into pieces of a few work-groups give the same image as whole-image
// launches: the work items are the same, only their launches differ.
TEST(BoundedLaunches, ShortLaunchesRenderTheSameImage) {
  for (const char* method : {"pt", "ibpt"}) {
    LoadOptions lo;
    lo.width = lo.height = 48;
    RenderSettings st;
    st.method = ParseMethod(method);
    st.spp = 4;
    st.pass_size = 1;  // four passes of one sample per pixel, on any machine
    st.progress = false;
    st.pass_seconds = 1e9;  // no launch is cut: one launch per pass
    Scene a = LoadScene(CornellBox(), lo);
    RenderResult whole = Render(a, st);
    st.pass_seconds = 1e-7;  // every launch too long: each halves the next, down to one work-group
    Scene b = LoadScene(CornellBox(), lo);
    RenderResult cut = Render(b, st);
    EXPECT_EQ(whole.stats.spp, 4) << method;
    EXPECT_EQ(cut.stats.spp, 4) << method;
    EXPECT_EQ(whole.stats.launches, 4) << method;
    EXPECT_EQ(cut.stats.launches, LaunchesWhenEveryLaunchIsTooLong(48 * 48, 64, 4)) << method;
    double worst = 0;
    for (const Image* im : {&whole.direct, &whole.indirect}) {
      const Image& other = im == &whole.direct ? cut.direct : cut.indirect;
      ASSERT_EQ(im->data.size(), other.data.size());
      worst = std::max(worst, WorstRelative(other, *im, 1e-3).rel);
    }
    std::printf("%s: %ld launches against %ld, largest relative pixel difference %.2e\n", method,
                long(cut.stats.launches), long(whole.stats.launches), worst);
    // Float sums in another order (IBPT's splats are atomic adds): measured 0 (pt), 3.2e-7 to 5.3e-7 (ibpt, 5 runs).
    EXPECT_LT(worst, 1e-5) << method;
  }
}
