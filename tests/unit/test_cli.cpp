// The command line end to end: what a user sees for good and bad input.
#include <gtest/gtest.h>

#include <selmlt/image.h>
#include <selmlt/render.h>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "mini_gltf.h"
#include "render/omc_choice.h"
#include "test_support.h"

using namespace selmlt;
namespace fs = std::filesystem;

namespace {
using test::CliRun;
CliRun Selmlt(const std::string& args, const std::string& env = "") { return test::RunSelmlt(args, env); }

std::string CornellBox() { return test::SourceDir() + "/scenes/cornell-box/cornell-box.gltf"; }
std::string Spheres() { return test::SharedDir() + "/scenes/conv-CornellBox-Sphere/CornellBox-Sphere.gltf"; }

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

// The number after `key` in `text` (NaN when `key` is not there).
double NumberAfter(const std::string& text, const std::string& key) {
  size_t at = text.find(key);
  return at == std::string::npos ? std::nan("") : std::atof(text.c_str() + at + key.size());
}

// An 8-bit image file as its bytes (channels interleaved); width 0 when unreadable.
struct Bytes8 {
  int width = 0, height = 0, channels = 0;
  std::vector<unsigned char> px;
};
Bytes8 ReadBytes8(const std::string& path) {
  Bytes8 b;
  auto in = OIIO::ImageInput::open(path);
  if (!in) return b;
  const OIIO::ImageSpec& s = in->spec();
  b.px.resize(size_t(s.width) * s.height * s.nchannels);
  if (!in->read_image(0, 0, 0, s.nchannels, OIIO::TypeDesc::UINT8, b.px.data())) return b;
  b.width = s.width, b.height = s.height, b.channels = s.nchannels;
  return b;
}

// The named channel of an EXR ("gbuffer.depth"), row by row; empty when absent.
std::vector<float> ExrChannel(const std::string& path, const std::string& name) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) return {};
  const OIIO::ImageSpec& s = in->spec();
  int c = -1;
  for (int i = 0; i < s.nchannels; ++i)
    if (s.channel_name(i) == name) c = i;
  if (c < 0) return {};
  std::vector<float> v(size_t(s.width) * s.height);
  if (!in->read_image(0, 0, c, c + 1, OIIO::TypeDesc::FLOAT, v.data())) return {};
  return v;
}

// The PNG byte the README's tone map gives a linear value: 8-bit sRGB of value x 2^EV,
// clamped to [0, 1]; written out here anew, as ToneMapSrgb and WritePngSrgb round.
float ToneMappedFloat(float linear, double ev) {
  const double v = double(linear) * std::exp2(ev);
  return float(!(v > 0) ? 0 : v >= 1 ? 1 : v < 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1 / 2.4) - 0.055);
}
int To8(float v) { return int(std::lround(255.0 * double(std::clamp(v, 0.0f, 1.0f)))); }
int ToneMapped8(float linear, double ev) { return To8(ToneMappedFloat(linear, ev)); }

// How many bytes of `png` differ from the tone-mapped `img` (RGB both), at `ev`.
size_t ToneMapMismatches(const Bytes8& png, const Image& img, double ev) {
  size_t bad = 0;
  for (size_t k = 0; k < img.data.size() && k < png.px.size(); ++k) bad += png.px[k] != ToneMapped8(img.data[k], ev);
  return bad;
}

// The last progress line of a log ("" when none).
std::string LastProgressLine(const std::string& err) {
  std::string last;
  for (const std::string& l : Lines(err))
    if (l.find(" elapsed ") != std::string::npos) last = l;
  return last;
}

// What --no-progress must silence: any progress line (a loop's, MMLT's bootstrap, the
// selective method's mask) and any carriage return (planted: progress forced on: the pt,
// mmlt and selective runs that pass --no-progress failed).
void ExpectNoProgress(const CliRun& r, const std::string& what) {
  EXPECT_EQ(r.err.find("elapsed"), std::string::npos) << what << " --no-progress:\n" << r.err;
  EXPECT_EQ(r.err.find('\r'), std::string::npos) << what;
}

// The default device as `selmlt devices` describes it (its line marked *).
std::string DefaultDeviceDescription() {
  CliRun r = Selmlt("devices");
  for (const std::string& l : Lines(r.out))
    if (l.rfind("* ", 0) == 0 && l.find(": ") != std::string::npos) return l.substr(l.find(": ") + 2);
  return "";
}

// selmlt in the background with its stderr on a pipe whose both ends this test holds:
// filling the pipe holds the process at its next line on stderr, so that a signal is
// sure to arrive before the process can finish what the signal before it began.
class PipedSelmlt {
 public:
  // `gated`: the process waits before it starts selmlt until Open(), so that a test may
  // prepare files named by its pid (Pid()).
  explicit PipedSelmlt(const std::vector<std::string>& args, bool gated = false) {
    // Everything the child needs made before fork(): between fork and exec only calls
    // that are safe in a copy of a threaded process.
    const std::string bin = test::SelmltBinary();
    std::vector<char*> argv = {const_cast<char*>(bin.c_str())};
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    int p[2];
    if (::pipe(p) != 0 || (gated && ::pipe(gate_) != 0)) return;
    pid_ = ::fork();
    if (pid_ == 0) {
      if (gated) {
        char go;
        ::close(gate_[1]);
        if (::read(gate_[0], &go, 1) != 1) ::_exit(127);
      }
      ::dup2(p[1], 2);
      const int null = ::open("/dev/null", O_WRONLY);
      ::dup2(null, 1);
      ::execv(bin.c_str(), argv.data());
      ::_exit(127);
    }
    ::close(p[1]);
    read_ = p[0];
    ::fcntl(read_, F_SETFL, O_NONBLOCK);
    // A second open of the same pipe: O_NONBLOCK here must not reach selmlt's stderr,
    // which shares the first one's file description.
    write_ = ::open(("/proc/" + std::to_string(::getpid()) + "/fd/" + std::to_string(read_)).c_str(),
                    O_WRONLY | O_NONBLOCK);
  }
  ~PipedSelmlt() {
    if (pid_ > 0 && !ended_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    if (read_ >= 0) ::close(read_);
    if (write_ >= 0) ::close(write_);
    Open();
  }
  int Pid() const { return pid_; }
  void Open() {
    if (gate_[1] < 0) return;
    (void)!::write(gate_[1], "g", 1);
    ::close(gate_[0]);
    ::close(gate_[1]);
    gate_[0] = gate_[1] = -1;
  }
  bool Started() const { return pid_ > 0 && read_ >= 0 && write_ >= 0; }
  // What it wrote on stderr so far (the filler left out).
  const std::string& Text() {
    char buf[4096];
    for (ssize_t n; (n = ::read(read_, buf, sizeof buf)) > 0;)
      for (ssize_t i = 0; i < n; ++i)
        if (buf[i] != '\0') text_ += buf[i];
    return text_;
  }
  // Until its stderr holds `s`; false when it ended first or after `timeout_s`.
  bool WaitForText(const std::string& s, double timeout_s) {
    return Poll([&] { return Text().find(s) != std::string::npos; }, timeout_s);
  }
  // Fills the pipe: selmlt's next write to stderr blocks until the test reads.
  void Fill() {
    const std::vector<char> zeros(4096, '\0');
    while (::write(write_, zeros.data(), zeros.size()) > 0) {
    }
    while (::write(write_, zeros.data(), 1) > 0) {
    }
  }
  // Until `sig` sent to it has been delivered (no longer pending for the process or any
  // of its threads): a second signal then is a second delivery, not merged with it.
  bool WaitDelivered(int sig, double timeout_s) {
    const unsigned long long bit = 1ull << (sig - 1);
    auto pending = [&](const std::string& status, const char* key) {
      std::ifstream f(status);
      for (std::string l; std::getline(f, l);)
        if (l.rfind(key, 0) == 0) return (std::stoull(l.substr(std::strlen(key)), nullptr, 16) & bit) != 0;
      return false;
    };
    const std::string proc = "/proc/" + std::to_string(pid_);
    return Poll(
        [&] {
          std::error_code ec;
          if (pending(proc + "/status", "ShdPnd:")) return false;
          for (auto& t : fs::directory_iterator(proc + "/task", ec))
            if (pending(t.path().string() + "/status", "SigPnd:")) return false;
          return !ec;
        },
        timeout_s);
  }
  void Signal(int sig) { ::kill(pid_, sig); }
  // Its exit code (-1 killed by a signal), reading stderr meanwhile; -2 after `timeout_s`.
  int Wait(double timeout_s) {
    int code = -2;
    Poll(
        [&] {
          Text();
          int status = 0;
          if (::waitpid(pid_, &status, WNOHANG) != pid_) return false;
          ended_ = true;
          code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
          Text();
          return true;
        },
        timeout_s);
    return code;
  }

 private:
  template <class F>
  bool Poll(F event, double timeout_s) {
    const auto t0 = std::chrono::steady_clock::now();
    for (;;) {
      if (event()) return true;
      if (ended_ || std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > timeout_s) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  int pid_ = -1, read_ = -1, write_ = -1, gate_[2] = {-1, -1};
  bool ended_ = false;
  std::string text_;
};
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
  EXPECT_NE(r.err.find("M paths/s"), std::string::npos) << r.err;
  // The default method is the selective one; under --spp 2 its mask takes both samples
  // (the box has no hard pixel: they are the image), and under --spp 1, which leaves the
  // variance mask no two halves, its OMC method renders alone.
  EXPECT_EQ(test::HeaderAttribute(dir + "/a.exr", "selmlt:method"), "selective");
  EXPECT_EQ(test::HeaderAttribute(dir + "/a.exr", "selmlt:omc_spp"), "2");
  CliRun one = Selmlt("render " + CornellBox() + " -o " + dir + "/one.exr --spp 1 --width 8 --height 8 --no-progress");
  ASSERT_EQ(one.code, 0) << one.err;
  EXPECT_EQ(test::HeaderAttribute(dir + "/one.exr", "selmlt:method"), "ibpt");
  EXPECT_EQ(test::HeaderAttribute(dir + "/one.exr", "selmlt:spp"), "1");
  // The PNG is the image under the README's tone map, byte for byte (planted: a gamma of
  // 2.2 instead of the sRGB curve moved 1,341 of 2,304 bytes); the box lights most pixels.
  Bytes8 png = ReadBytes8(dir + "/a.png");
  ASSERT_EQ(png.width, 32);
  ASSERT_EQ(png.height, 24);
  ASSERT_EQ(png.channels, 3);
  EXPECT_EQ(ToneMapMismatches(png, img, 0), 0u);
  size_t lit = 0;
  for (unsigned char b : png.px) lit += b > 0;
  EXPECT_GT(lit, png.px.size() / 2);
}

// --exposure EV scales the PNG's linear values by 2^EV before the tone map; the EXR is
// not scaled (the same render at the same seed with and without it).
TEST(Cli, ExposureScalesThePngByTwoToTheEv) {
  std::string dir = test::TempDir();
  // A fixed pass size: the same EXR on both runs, bit for bit.
  const std::string base = "render " + CornellBox() + " --method pt --spp 2 --pass-size 1 --width 24 --height 24 --no-progress";
  ASSERT_EQ(Selmlt(base + " -o " + dir + "/a.exr --png " + dir + "/a.png").code, 0);
  {
    const double ev = 1.0;
    CliRun r = Selmlt(base + " -o " + dir + "/b.exr --png " + dir + "/b.png --exposure " + std::to_string(ev));
    ASSERT_EQ(r.code, 0) << r.err;
    Image a = ReadImage(dir + "/a.exr"), b = ReadImage(dir + "/b.exr");
    double mean_a = 0, mean_b = 0;
    for (size_t k = 0; k < a.data.size(); ++k) mean_a += a.data[k], mean_b += b.data[k];
    EXPECT_EQ(mean_a, mean_b) << "the EXR changed with --exposure " << ev;
    Bytes8 pa = ReadBytes8(dir + "/a.png"), pb = ReadBytes8(dir + "/b.png");
    ASSERT_EQ(pb.width, 24);
    // Planted: e^EV instead of 2^EV moved 1,489 of 1,728 bytes.
    EXPECT_EQ(ToneMapMismatches(pb, b, ev), 0u) << ev;
    long sa = 0, sb = 0;
    for (size_t k = 0; k < pa.px.size(); ++k) sa += pa.px[k], sb += pb.px[k];
    EXPECT_GT(sb, sa);
  }
}

// The header as main.cpp writes it, and the G-buffer layer of the first hit through each
// pixel centre, at pixels whose hit follows from the Cornell box's geometry (walls at
// x = +-0.5, back wall z = -0.5, floor y = 0; camera at (0, 0.5, 1.92) looking down -z,
// yfov 0.69 rad): the back wall above the tall block, the floor in front of both
// blocks, the middle of the left and right walls.
TEST(Cli, ExrHeaderAndGBufferAsTheCliWritesThem) {
  std::string dir = test::TempDir();
  const int n = 33;  // odd: the middle column's rays lie in the plane x = 0
  const std::string f = dir + "/g.exr";
  CliRun r = Selmlt("render " + CornellBox() + " -o " + f + " --method pt --spp 3 --seed 7 --max-depth 5 --no-progress --width " +
                    std::to_string(n) + " --height " + std::to_string(n));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(test::HeaderAttribute(f, "selmlt:scene"), CornellBox());
  EXPECT_EQ(test::HeaderAttribute(f, "selmlt:method"), "pt");
  EXPECT_EQ(test::HeaderAttribute(f, "selmlt:spp"), "3");
  EXPECT_EQ(test::HeaderAttribute(f, "selmlt:seed"), "7");
  EXPECT_EQ(test::HeaderAttribute(f, "selmlt:max_depth"), "5");
  EXPECT_EQ(test::HeaderAttribute(f, "selmlt:interrupted"), "no");
  const size_t dev = r.err.find("device: ");
  ASSERT_NE(dev, std::string::npos) << r.err;
  EXPECT_EQ(test::HeaderAttribute(f, "selmlt:device"), r.err.substr(dev + 8, r.err.find('\n', dev) - dev - 8));
  ExpectNoProgress(r, "pt");
  EXPECT_GE(std::atol(test::HeaderAttribute(f, "selmlt:launches").c_str()), 1);
  const double seconds = std::atof(test::HeaderAttribute(f, "selmlt:seconds").c_str());
  EXPECT_NEAR(seconds, NumberAfter(r.err, "; render "), 0.0051) << r.err;  // the log's, to its 2 decimals
  EXPECT_FALSE(test::HeaderAttribute(f, "selmlt:longest_launch_seconds").empty());
  EXPECT_TRUE(test::HeaderAttribute(f, "selmlt:mmlt_b").empty()) << "an MMLT attribute on a pt render";

  std::map<std::string, std::vector<float>> g;
  for (const char* c : {"object", "material", "depth", "nx", "ny", "nz", "flags"}) {
    g[c] = ExrChannel(f, std::string("gbuffer.") + c);
    ASSERT_EQ(g[c].size(), size_t(n * n)) << c;
  }
  const double t = std::tan(0.5 * 0.69);
  struct Expect {
    const char* what;
    int x, y;
    int object, material;  // node order (walls, left-wall, right-wall, ...), material order (white, red, green, light)
    double nx, ny, nz;
    // The plane hit: its distance from the camera along the axis it is normal to.
    int axis;
    double along;
  };
  for (const Expect& e : {Expect{"back wall", 16, 9, 0, 0, 0, 0, 1, 2, 2.42},
                          Expect{"floor", 16, 31, 0, 0, 0, 1, 0, 1, 0.5},
                          Expect{"left wall", 1, 16, 1, 1, 1, 0, 0, 0, 0.5},
                          Expect{"right wall", 31, 16, 2, 2, -1, 0, 0, 0, 0.5}}) {
    const double sx = (2.0 * (e.x + 0.5) / n - 1) * t, sy = (1 - 2.0 * (e.y + 0.5) / n) * t;
    const double dir[3] = {sx, sy, -1};
    const double depth = e.along / std::fabs(dir[e.axis]) * std::sqrt(sx * sx + sy * sy + 1);
    const size_t p = size_t(e.y) * n + e.x;
    EXPECT_EQ(g["object"][p], float(e.object)) << e.what;
    EXPECT_EQ(g["material"][p], float(e.material)) << e.what;
    EXPECT_EQ(g["flags"][p], 0.0f) << e.what;
    // Float ray-plane distances against these in double: measured within 1.3e-7 relative,
    // the normals exact; bound 1e-6 (planted: nx and ny swapped in main.cpp failed 6).
    EXPECT_NEAR(g["depth"][p], depth, 1e-6 * depth) << e.what;
    EXPECT_NEAR(g["nx"][p], e.nx, 1e-6) << e.what;
    EXPECT_NEAR(g["ny"][p], e.ny, 1e-6) << e.what;
    EXPECT_NEAR(g["nz"][p], e.nz, 1e-6) << e.what;
  }
}

namespace {

// A unit quad of `material` (glTF JSON) seen from a camera 2 in front of it, with uvs:
// the file written into dir.
std::string MaterialQuadScene(const std::string& dir, const std::string& name, const std::string& material,
                              const std::string& extensions_used) {
  test::MiniGltf q = test::Quad();
  q.uvs = {0, 0, 1, 0, 1, 1, 0, 1};
  q.material = material;
  q.top = R"("extensionsUsed":)" + extensions_used + ",";
  q.scene_nodes = "[0,1]";
  q.top += R"("cameras":[{"type":"perspective","perspective":{"yfov":0.8,"znear":0.1}}],)";
  q.extra_nodes = R"(,{"camera":0,"translation":[0.5,0.5,2]})";
  return test::Write(dir, name + ".gltf", q.Json());
}

// `method` renders `scene` under --env-white with `budget` into `exr`: exit 0, a finite
// image with light in it.
void ExpectFiniteLitImage(const std::string& scene, const std::string& method, const std::string& budget,
                          const std::string& exr) {
  CliRun r = Selmlt("render " + scene + " --env-white --method " + method + " " + budget +
                    " --width 16 --height 16 --no-progress -o " + exr);
  ASSERT_EQ(r.code, 0) << method << ": " << r.err;
  std::vector<float> rgb = ExrChannel(exr, "R");
  ASSERT_EQ(rgb.size(), 256u) << method;
  double sum = 0;
  for (float v : rgb) {
    ASSERT_TRUE(std::isfinite(v)) << method;
    sum += v;
  }
  EXPECT_GT(sum, 0.0) << method;
}

}  // namespace

// A material with KHR_materials_anisotropy and KHR_materials_sheen, end to end: `info` names
// the features and the material's layers, and PT and MMLT render it to a finite, lit image
// (every program's build with both features: KernelBuild; the methods' agreement on them:
// MethodsAgree.AnisotropyAndSheenInTheCornellBox).
TEST(Cli, AnisotropyAndSheenFromInfoToImage) {
  std::string dir = test::TempDir();
  const std::string scene = MaterialQuadScene(
      dir, "brushed-velvet",
      R"({"name":"brushed-velvet","pbrMetallicRoughness":{"metallicFactor":0.5,"roughnessFactor":0.3},)"
      R"("extensions":{"KHR_materials_anisotropy":{"anisotropyStrength":0.6,"anisotropyRotation":0.5236},)"
      R"("KHR_materials_sheen":{"sheenColorFactor":[0.8,0.4,0.2],"sheenRoughnessFactor":0.5}}})",
      R"(["KHR_materials_anisotropy","KHR_materials_sheen"])");
  CliRun info = Selmlt("info " + scene + " --env-white");
  ASSERT_EQ(info.code, 0) << info.err;
  EXPECT_NE(info.out.find("anisotropy sheen"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("anisotropy 0.6 at 30 deg sheen (0.8 0.4 0.2) roughness 0.5"), std::string::npos) << info.out;
  EXPECT_EQ(info.err.find("KHR_materials"), std::string::npos) << "reported unsupported: " << info.err;
  ExpectFiniteLitImage(scene, "pt", "--spp 4", dir + "/pt.exr");
  ExpectFiniteLitImage(scene, "mmlt", "--mutations-per-pixel 4", dir + "/mmlt.exr");
}

// KHR_materials_dispersion, end to end: `info` names the feature and the material's
// dispersion with its Abbe number, and PT renders it to a finite, lit image (the physics:
// tests/convergence, Dispersion.SlabShiftsEachColourAsSnellSays and the furnace).
TEST(Cli, DispersionFromInfoToImage) {
  std::string dir = test::TempDir();
  const std::string scene = MaterialQuadScene(
      dir, "flint",
      R"({"name":"flint","extensions":{"KHR_materials_transmission":{"transmissionFactor":1},)"
      R"("KHR_materials_volume":{"thicknessFactor":0.1},"KHR_materials_dispersion":{"dispersion":0.5}}})",
      R"(["KHR_materials_transmission","KHR_materials_volume","KHR_materials_dispersion"])");
  CliRun info = Selmlt("info " + scene + " --env-white");
  ASSERT_EQ(info.code, 0) << info.err;
  const size_t features = info.out.find("features:");
  ASSERT_NE(features, std::string::npos) << info.out;
  EXPECT_NE(info.out.substr(features, info.out.find('\n', features) - features).find(" dispersion"), std::string::npos)
      << info.out;
  EXPECT_NE(info.out.find("dispersion 0.5 (Abbe 40)"), std::string::npos) << info.out;
  EXPECT_EQ(info.err.find("KHR_materials"), std::string::npos) << "reported unsupported: " << info.err;
  ExpectFiniteLitImage(scene, "pt", "--spp 4", dir + "/flint.exr");
}

// --camera picks the glTF camera: two cameras 3 and 5 in front of a unit quad, seen in
// the G-buffer's depth at the middle pixel and a miss (flag 2, object -1) at a corner;
// a camera the scene lacks is one line, exit 2, nothing written.
TEST(Cli, CameraPicksTheGltfCamera) {
  std::string dir = test::TempDir();
  test::MiniGltf q = test::Quad();
  q.top = R"("cameras":[{"type":"perspective","perspective":{"yfov":0.5,"znear":0.1}},)"
          R"({"type":"perspective","perspective":{"yfov":0.5,"znear":0.1}}],)";
  q.scene_nodes = "[0,1,2]";
  q.extra_nodes = R"(,{"camera":0,"translation":[0.5,0.5,3]},{"camera":1,"translation":[0.5,0.5,5]})";
  const std::string scene = test::Write(dir, "two-cameras.gltf", q.Json());
  const std::string base = "render " + scene + " --spp 1 --width 33 --height 33 --no-progress";
  for (int cam : {0, 1}) {
    const std::string f = dir + "/c" + std::to_string(cam) + ".exr";
    CliRun r = Selmlt(base + " -o " + f + " --camera " + std::to_string(cam));
    ASSERT_EQ(r.code, 0) << r.err;
    std::vector<float> depth = ExrChannel(f, "gbuffer.depth"), flags = ExrChannel(f, "gbuffer.flags"),
                       object = ExrChannel(f, "gbuffer.object");
    ASSERT_EQ(depth.size(), 33u * 33u);
    EXPECT_NEAR(depth[16 * 33 + 16], cam == 0 ? 3.0 : 5.0, 1e-5) << cam;
    EXPECT_EQ(flags[16 * 33 + 16], 0.0f);
    EXPECT_EQ(flags[0], 2.0f) << "the corner ray passes beside the quad";
    EXPECT_EQ(object[0], -1.0f);
  }
  CliRun r = Selmlt(base + " -o " + dir + "/c2.exr --camera 2");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "error: " + scene + ": camera 2 requested but the scene has 2 camera(s)\n");
  EXPECT_FALSE(fs::exists(dir + "/c2.exr"));
  r = Selmlt(base + " -o " + dir + "/c2.exr --camera -1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--camera: Value -1 not in range 0 to"), std::string::npos) << r.err;
}

// SELMLT_DEVICE chooses the device when --device is not given (README): an index, or part
// of its name; one that matches nothing is one line, exit 1; --device wins over it.
TEST(Cli, SelmltDeviceChoosesTheDevice) {
  std::string dir = test::TempDir();
  const std::string device = DefaultDeviceDescription();
  ASSERT_FALSE(device.empty());
  const std::string base = "render " + CornellBox() + " --spp 1 --width 16 --height 16 --no-progress -o " + dir;
  CliRun r = Selmlt(base + "/a.exr", "SELMLT_DEVICE=0");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("device: " + device + "\n"), std::string::npos) << r.err;
  EXPECT_EQ(test::HeaderAttribute(dir + "/a.exr", "selmlt:device"), device);
  r = Selmlt(base + "/b.exr", "SELMLT_DEVICE=no-such-device");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, "error: no OpenCL device matches 'no-such-device' (see 'selmlt devices')\n");
  EXPECT_FALSE(fs::exists(dir + "/b.exr"));
  r = Selmlt(base + "/b.exr", "SELMLT_DEVICE=99");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("error: no OpenCL device with index 99 (there are "), std::string::npos) << r.err;
  EXPECT_EQ(Lines(r.err).size(), 1u) << r.err;
  r = Selmlt(base + "/c.exr --device 0", "SELMLT_DEVICE=no-such-device");
  EXPECT_EQ(r.code, 0) << r.err;
}

// On PoCL no kernel is compiled again at its first launch (src/cl/device.cpp): the kernel
// cache a render leaves holds only the generic work-group functions ("0-0-0"), not one
// per launch shape; a value of POCL_WORK_GROUP_SPECIALIZATION the user set stays.
std::vector<std::string> PoclVariants(const std::string& cache) {
  std::vector<std::string> v;  // CACHE/xx/PROGRAM/KERNEL/VARIANT
  for (auto it = fs::recursive_directory_iterator(cache); it != fs::recursive_directory_iterator(); ++it)
    if (it.depth() == 3 && it->is_directory()) v.push_back(it->path().filename().string());
  return v;
}

TEST(Cli, PoclRunsTheGenericWorkGroupFunctionsBuiltWithTheProgram) {
  if (DefaultDeviceDescription().find("Portable Computing Language") == std::string::npos)
    GTEST_SKIP() << "not PoCL";
  const std::string dir = test::TempDir();
  const std::string args = "render " + CornellBox() + " --method pt --spp 2 --width 16 --height 16 --no-progress -o ";
  CliRun r = Selmlt(args + dir + "/a.exr", "env -u POCL_WORK_GROUP_SPECIALIZATION POCL_CACHE_DIR=" + dir + "/ours");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::vector<std::string> ours = PoclVariants(dir + "/ours");
  ASSERT_FALSE(ours.empty());
  for (const std::string& v : ours) EXPECT_EQ(v, "0-0-0");
  r = Selmlt(args + dir + "/b.exr", "POCL_WORK_GROUP_SPECIALIZATION=1 POCL_CACHE_DIR=" + dir + "/users");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::vector<std::string> users = PoclVariants(dir + "/users");
  EXPECT_TRUE(std::any_of(users.begin(), users.end(), [](const std::string& v) { return v != "0-0-0"; }));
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
    // In a log (stderr is a file here) the final progress line is printed with the whole
    // budget done: samples, mutations (at least one per chain: more than asked for), or
    // the selective method's OMC samples. Planted: --no-progress forced on: failed.
    const std::string last = LastProgressLine(r.err);
    if (method == "selective") {
      // MMLT's part only while MMLT runs: never where the summary says it did not run. The
      // samples are the image's, the mask's (--omc auto's trial renders) included.
      const std::string omc = test::HeaderAttribute(f, "selmlt:omc");
      EXPECT_EQ(last.rfind("selective  " + omc + " 4 spp  ", 0), 0u) << last << "\n" << r.err;
      const bool progress_mmlt = last.find("  mmlt ") != std::string::npos;
      EXPECT_TRUE(!progress_mmlt || r.err.find(", mmlt ") != std::string::npos) << last << "\n" << r.err;
    } else {
      double done = 0, target = -1;
      char unit[32] = {0};
      EXPECT_EQ(std::sscanf(last.c_str(), (method + "  %lf/%lf %31s").c_str(), &done, &target, unit), 3) << last;
      EXPECT_EQ(done, target) << last;
      EXPECT_STREQ(unit, method == "mmlt" || method == "mis" ? "mutations/px" : "spp") << last;
    }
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
    ExpectNoProgress(r, c.args);
  }
  // The selective method sizes its bootstrap by its own budget the same way: 32x32 pixels
  // x 4 mutations = 4096 paths, over lengths 3..8 (the direct ones are left to the OMC
  // method): 4098, the next multiple of 6. (At 8 spp the paper's mask makes about half the
  // Cornell box hard, so MMLT runs; the default variance mask leaves it to IBPT.)
  CliRun r = Selmlt("render " + box + " -o " + dir + "/s.exr --method selective --max-depth 7 --no-progress "
                    "--width 32 --height 32 --spp 8 --mask-spp 4 --mutations-per-pixel 4 --mask paper");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("bootstrap of 4098 paths"), std::string::npos) << r.err;
  ExpectNoProgress(r, "selective");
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
  // The header: the log's b and mutations per pixel (to the log's digits), no spp.
  const std::string m = dir + "/m.exr";
  EXPECT_EQ(test::HeaderAttribute(m, "selmlt:method"), "mmlt");
  EXPECT_EQ(test::HeaderAttribute(m, "selmlt:mmlt_light"), "all");
  EXPECT_EQ(test::HeaderAttribute(m, "selmlt:spp"), "0");
  const double b = NumberAfter(r.err, "mmlt: b = ");
  EXPECT_NEAR(std::atof(test::HeaderAttribute(m, "selmlt:mmlt_b").c_str()), b, 1e-5 * b) << r.err;  // %.6g in the log
  EXPECT_NEAR(std::atof(test::HeaderAttribute(m, "selmlt:mutations_per_pixel").c_str()),
              NumberAfter(r.err, "chains; "), 0.0051) << r.err;  // %.2f in the log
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

// --small-step: the largest small step in primary sample space. Tiny steps barely move a
// path, so nearly all are accepted; steps up to 0.5 move it anywhere and many are
// rejected (measured at these settings: 100.0 % against 44.6 %; a fixed pass size, so
// the same chains every run; planted: the option ignored, both 96.1 %).
TEST(Cli, MmltSmallStepSetsTheStepSize) {
  std::string dir = test::TempDir();
  const std::string base = "render " + CornellBox() + " -o " + dir + "/m.exr --method mmlt --mutations-per-pixel 8 "
                           "--width 16 --height 16 --pass-size 4 --no-progress --small-step ";
  CliRun tiny = Selmlt(base + "1e-4"), wide = Selmlt(base + "0.5");
  ASSERT_EQ(tiny.code, 0) << tiny.err;
  ASSERT_EQ(wide.code, 0) << wide.err;
  const double a_tiny = NumberAfter(tiny.err, "small steps "), a_wide = NumberAfter(wide.err, "small steps ");
  EXPECT_GE(a_tiny, 99.0) << tiny.err;
  EXPECT_LE(a_wide, 80.0) << wide.err;
}

// --mmlt-normalisation omc scales MMLT's image per mask class so that its total is alpha x
// the OMC image's total there (selective.cpp NormaliseByOmc). On the eps class the EXR
// holds both sides: indirect_omc = I_omc (1 - eps) under the blend, indirect_mcmc = MMLT's
// scaled image. Checked by luminance sums: measured equal to 1.4e-9 relative, bound 1e-6
// (float rounding); with bootstrap normalisation (planted: omc ignored) 6.2 % apart.
TEST(Cli, SelectiveMmltNormalisationOmc) {
  std::string dir = test::TempDir();
  const double eps = 0.25;
  const std::string base = "render " + Spheres() + " --width 32 --height 32 --method selective --spp 8 --mask-spp 4 "
                           "--mutations-per-pixel 8 --pass-size 2 --no-progress --eps 0.25 --mask paper --mmlt-gate mask -o " + dir + "/";
  auto lum = [](const Image& im, size_t p) {
    return 0.2126 * im.data[p * 3] + 0.7152 * im.data[p * 3 + 1] + 0.0722 * im.data[p * 3 + 2];
  };
  auto ratio = [&](const std::string& f) {
    Image alpha = ReadImage(f, "alpha"), omc = ReadImage(f, "indirect_omc"), mcmc = ReadImage(f, "indirect_mcmc");
    double t_omc = 0, t_mcmc = 0;
    size_t soft = 0;
    for (size_t p = 0; p < alpha.pixels(); ++p)
      if (alpha.data[p * 3] < 1.0f) {
        t_omc += eps / (1 - eps) * lum(omc, p);
        t_mcmc += lum(mcmc, p);
        ++soft;
      }
    EXPECT_GT(soft, 0u) << f;
    EXPECT_GT(t_omc, 0) << f;
    return t_mcmc / t_omc;
  };
  CliRun r = Selmlt(base + "omc.exr --mmlt-normalisation omc");
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_EQ(test::HeaderAttribute(dir + "/omc.exr", "selmlt:decision"), "selective") << r.err;
  EXPECT_NEAR(ratio(dir + "/omc.exr"), 1.0, 1e-6);
  r = Selmlt(base + "boot.exr");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_GT(std::fabs(ratio(dir + "/boot.exr") - 1.0), 1e-3) << "the check cannot tell the two apart";
}

// The selective method's outputs (every stage of the mask as a layer, the composite's two
// indirect terms, the mask picture), its decision line, and its refusals.
TEST(Cli, SelectiveLayersMaskPictureAndRefusals) {
  std::string dir = test::TempDir();
  const std::string spheres = test::SharedDir() + "/scenes/conv-CornellBox-Sphere/CornellBox-Sphere.gltf";
  // --omc named: at 32x32 and 8 spp --omc auto's choice is the trial's noise, not this test's subject.
  const std::string base = "render " + spheres + " --width 32 --height 32 --method selective --omc ibpt --spp 8 "
                           "--mask-spp 4 --mutations-per-pixel 8 --mmlt-gate mask ";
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
  EXPECT_EQ(test::HeaderAttribute(f, "selmlt:method"), "selective");
  EXPECT_EQ(test::HeaderAttribute(f, "selmlt:omc"), "ibpt");
  EXPECT_EQ(test::HeaderAttribute(f, "selmlt:composite"), "binary");
  EXPECT_EQ(test::HeaderAttribute(f, "selmlt:decision"), "selective");
  EXPECT_EQ(test::HeaderAttribute(f, "selmlt:omc_spp"), "8");
  // ReadImage gives the one-channel alpha as grey RGB: `hard` counted each pixel 3 times.
  EXPECT_NEAR(std::atof(test::HeaderAttribute(f, "selmlt:hard_share").c_str()), double(hard) / (3 * 1024), 1e-6);
  EXPECT_GT(std::atof(test::HeaderAttribute(f, "selmlt:mmlt_b").c_str()), 0);

  // The PNG is the tone-mapped image except where the binary composite's seams are
  // smoothed (only pixels whose alpha differs from a 4-neighbour's); the mask picture
  // is that PNG with region borders black and hard pixels tinted red (main.cpp).
  Image regions = ReadImage(f, "regions");
  Bytes8 png = ReadBytes8(dir + "/s.png"), mask = ReadBytes8(dir + "/m.png");
  ASSERT_EQ(png.width, 32);
  ASSERT_EQ(mask.width, 32);
  ASSERT_EQ(mask.height, 32);
  size_t away_from_seams = 0, tone_off = 0, overlay_off = 0, borders = 0, tinted = 0;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      const size_t p = size_t(y) * 32 + x;
      const float a = alpha.data[p * 3];
      bool seam = false;
      for (auto [dx, dy] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
        const int qx = x + dx, qy = y + dy;
        if (qx >= 0 && qy >= 0 && qx < 32 && qy < 32) seam |= alpha.data[(size_t(qy) * 32 + qx) * 3] != a;
      }
      const float r0 = regions.data[p * 3];
      const bool border = (x + 1 < 32 && regions.data[(p + 1) * 3] != r0) || (y + 1 < 32 && regions.data[(p + 32) * 3] != r0);
      borders += border;
      for (int c = 0; c < 3; ++c) {
        const int m = mask.px[p * 3 + c];
        if (border) {
          overlay_off += m != 0;
          continue;
        }
        if (seam) continue;
        const int want = ToneMapped8(img.data[p * 3 + c], 0);
        tone_off += png.px[p * 3 + c] != want;
        if (a >= 1.0f) {
          const float srgb = ToneMappedFloat(img.data[p * 3 + c], 0);
          overlay_off += m != To8(c == 0 ? 0.5f * srgb + 0.5f : 0.5f * srgb);
          tinted += c == 0;
        } else {
          overlay_off += m != want;
        }
      }
      away_from_seams += !seam;
    }
  EXPECT_GT(away_from_seams, 512u);
  EXPECT_EQ(tone_off, 0u);
  EXPECT_GT(borders, 0u);
  EXPECT_GT(tinted, 0u);
  EXPECT_EQ(overlay_off, 0u);

  // Refusals: selective options for another method, an override naming nothing, a bad
  // value; nothing written.
  r = Selmlt("render " + spheres + " -o " + dir + "/x.exr --method ibpt --spp 1 --omc lt");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--omc applies to --method selective only"), std::string::npos) << r.err;
  r = Selmlt(base + "-o " + dir + "/y.exr --override teapot=mcmc");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--override teapot: no object, mesh or material of that name"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/y.exr"));
  r = Selmlt(base + "-o " + dir + "/y.exr --override rightSphere");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "error: --override rightSphere: expected OBJECT_OR_MATERIAL=mcmc|omc\n");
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

// --omc pt: the path tracer as the OMC half. With no hard pixel (the diffuse Cornell box)
// the image is the path tracer's own at the same seed and samples, sample for sample
// (measured identical; a mask pass that restarted the sample indices would repeat its
// samples and differ). With the blocks sent to MMLT the composite runs, and its image mean
// agrees with IBPT's at 1024 spp: measured 0.0-3.1 % apart over six seeds (standard
// deviation 1.2 %: the MMLT part at 64 mutations per pixel); bound 5 %.
// --omc auto tries PT and IBPT under seeds of their own and names its choice; the chosen
// method's two trial renders are the mask's samples and, with no MMLT, the image's first:
// the image is (24 film samples at the image's seed + 4 + 4 of the trial's seeds) / 32, each
// part the chosen method's own image at that seed and count (a mask pass after the trial,
// or trial samples dropped or counted twice, would move values by their noise, percents);
// where PT is chosen, blended with IBPT's two trial renders by the weight in the metadata.
TEST(Cli, SelectiveOmcAutoKeepsItsChoicesTrialRendersInTheImage) {
  std::string dir = test::TempDir();
  const std::string size = " --width 32 --height 32 --pass-size 8 --no-progress";
  const std::string common = " --method selective --spp 32 --mask-spp 8 --seed 5" + size;
  CliRun autorun = Selmlt("render " + CornellBox() + " -o " + dir + "/auto.exr --omc auto" + common);
  ASSERT_EQ(autorun.code, 0) << autorun.err;
  ASSERT_NE(autorun.err.find("no hard pixel in the mask (8 spp of"), std::string::npos) << autorun.err;
  const std::string chosen = test::HeaderAttribute(dir + "/auto.exr", "selmlt:omc");
  ASSERT_TRUE(chosen == "pt" || chosen == "ibpt") << chosen;
  EXPECT_EQ(test::HeaderAttribute(dir + "/auto.exr", "selmlt:omc_spp"), "32");
  // Under --spp the costs are relMSE x work: the same line, to its digits, in every run.
  auto cost_line = [](const std::string& err) {
    for (const std::string& l : Lines(err))
      if (l.rfind("selective: --omc auto: relMSE x work of pt ", 0) == 0) return l;
    return std::string();
  };
  ASSERT_FALSE(cost_line(autorun.err).empty()) << autorun.err;
  const std::string line = cost_line(autorun.err), verdict = "spp): " + chosen;
  EXPECT_EQ(line.substr(line.size() - std::min(line.size(), verdict.size())), verdict) << line;
  CliRun again = Selmlt("render " + CornellBox() + " -o " + dir + "/again.exr --omc auto" + common);
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_EQ(cost_line(again.err), cost_line(autorun.err));
  struct Part {
    uint32_t seed;
    int spp;
  };
  const Part parts[3] = {{5u, 24}, {5u ^ kTrialSeedMix[0], 4}, {5u ^ kTrialSeedMix[1], 4}};
  std::vector<Image> images;
  for (const Part& p : parts) {
    const std::string out = dir + "/part" + std::to_string(images.size()) + ".exr";
    CliRun r = Selmlt("render " + CornellBox() + " -o " + out + " --method " + chosen + " --spp " + std::to_string(p.spp) +
                      " --seed " + std::to_string(p.seed) + size);
    ASSERT_EQ(r.code, 0) << r.err;
    images.push_back(ReadImage(out));
  }
  // Where PT wins, IBPT's two trial renders join the image too, weighted as the metadata says
  // (LoserTrialWeight: about 0.3 at this budget); where IBPT wins, PT's do not (they may miss light).
  const std::string weight = test::HeaderAttribute(dir + "/auto.exr", "selmlt:omc_trial_weight");
  const double w = chosen == "pt" ? std::atof(weight.c_str()) : 0.0;
  if (chosen == "pt") {
    EXPECT_GT(w, 0.05) << weight;
    EXPECT_LT(w, 0.6) << weight;
  } else {
    EXPECT_EQ(weight, "");
  }
  std::vector<Image> loser;
  for (const Part& p : {parts[1], parts[2]}) {
    if (chosen != "pt") break;
    const std::string out = dir + "/loser" + std::to_string(loser.size()) + ".exr";
    CliRun r = Selmlt("render " + CornellBox() + " -o " + out + " --method ibpt --spp " + std::to_string(p.spp) +
                      " --seed " + std::to_string(p.seed) + size);
    ASSERT_EQ(r.code, 0) << r.err;
    loser.push_back(ReadImage(out));
  }
  const Image a = ReadImage(dir + "/auto.exr");
  double mean = 0;
  for (float v : images[0].data) mean += v / double(images[0].data.size());
  for (const Image& im : images) ASSERT_EQ(im.data.size(), a.data.size());
  // Equal to float rounding: the order of IBPT's atomic splat adds varies between runs.
  for (size_t i = 0; i < a.data.size(); ++i) {
    double want = (24.0 * images[0].data[i] + 4.0 * images[1].data[i] + 4.0 * images[2].data[i]) / 32.0;
    if (!loser.empty()) want = (1 - w) * want + w * 0.5 * (loser[0].data[i] + loser[1].data[i]);
    ASSERT_NEAR(a.data[i], want, 1e-5 * (std::fabs(want) + mean)) << "value " << i;
  }
}

// --omc auto end to end on a caustic: the glass torus's floor is lit through the glass, so
// PT's trial renders are dark where IBPT's light sub-paths carry the light, and PT loses
// whatever its costs say (the film's light-strategy sums reach the check, and only IBPT's).
// The diffuse Cornell box has no such pixels: there the costs decide.
TEST(Cli, SelectiveOmcAutoSeesTheLightThePathTracerMisses) {
  std::string dir = test::TempDir();
  const std::string common = " --omc auto --spp 16 --width 64 --height 64 --seed 1 --no-progress";
  const std::string torus = test::SourceDir() + "/scenes/glass-torus/glass-torus.gltf";
  CliRun r = Selmlt("render " + torus + " -o " + dir + "/torus.exr" + common);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("pt misses light that ibpt's light sub-paths carry"), std::string::npos) << r.err;
  EXPECT_EQ(test::HeaderAttribute(dir + "/torus.exr", "selmlt:omc"), "ibpt");
  r = Selmlt("render " + CornellBox() + " -o " + dir + "/box.exr" + common);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("misses light"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("selective: --omc auto: relMSE x work of pt "), std::string::npos) << r.err;
}

TEST(Cli, SelectiveWithThePathTracerAsOmc) {
  std::string dir = test::TempDir();
  const std::string common = " --width 32 --height 32 --pass-size 8 --seed 5 --no-progress";
  CliRun pt = Selmlt("render " + CornellBox() + " -o " + dir + "/pt.exr --method pt --spp 32" + common);
  ASSERT_EQ(pt.code, 0) << pt.err;
  CliRun sel = Selmlt("render " + CornellBox() + " -o " + dir + "/sel.exr --method selective --omc pt --spp 32 "
                      "--mask-spp 8" + common);
  ASSERT_EQ(sel.code, 0) << sel.err;
  EXPECT_NE(sel.err.find("no hard pixel in the mask (8 spp of pt)"), std::string::npos) << sel.err;
  EXPECT_EQ(test::HeaderAttribute(dir + "/sel.exr", "selmlt:omc"), "pt");
  const Image a = ReadImage(dir + "/pt.exr"), b = ReadImage(dir + "/sel.exr");
  ASSERT_EQ(a.data.size(), b.data.size());
  auto mean = [](const Image& im) {
    double m = 0;
    for (float v : im.data) m += v / double(im.data.size());
    return m;
  };
  double differ = 0;
  for (size_t i = 0; i < a.data.size(); ++i) differ = std::max(differ, double(std::fabs(a.data[i] - b.data[i])));
  EXPECT_LE(differ, 1e-6 * mean(a));

  CliRun ref = Selmlt("render " + CornellBox() + " -o " + dir + "/ref.exr --method ibpt --spp 1024 --width 32 "
                      "--height 32 --seed 99 --no-progress");
  ASSERT_EQ(ref.code, 0) << ref.err;
  CliRun blocks = Selmlt("render " + CornellBox() + " -o " + dir + "/blocks.exr --method selective --omc pt --spp 32 "
                         "--mask-spp 8 --mutations-per-pixel 64 --override short-block=mcmc --override tall-block=mcmc" +
                         common);
  ASSERT_EQ(blocks.code, 0) << blocks.err;
  EXPECT_NE(blocks.err.find("% of pixels are hard"), std::string::npos) << blocks.err;
  const double m_ref = mean(ReadImage(dir + "/ref.exr")), m_blocks = mean(ReadImage(dir + "/blocks.exr"));
  std::printf("image mean: ibpt 1024 spp %.5f, selective pt with the blocks to MMLT %.5f\n", m_ref, m_blocks);
  EXPECT_NEAR(m_blocks / m_ref, 1.0, 0.05);
}

// --lambertian-omc: the Cornell box is all Lambertian, so with it no pixel is hard and MMLT
// is not run; without it the paper's mask finds hard pixels there (light tracing's
// ordinary noise at 4 spp, which the default variance rule rightly leaves to LT).
TEST(Cli, SelectiveLambertianRegionsToOmc) {
  std::string dir = test::TempDir();
  const std::string base = "render " + CornellBox() + " -o " + dir + "/l.exr --width 32 --height 32 --method "
                           "selective --spp 8 --mask-spp 4 --omc lt --mask paper";
  CliRun r = Selmlt(base + " --lambertian-omc");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("no hard pixel in the mask"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("mmlt: b ="), std::string::npos) << r.err;
  r = Selmlt(base);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("% of pixels are hard"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("mmlt: b ="), std::string::npos) << r.err;
}

// --mcmc-share auto under a time budget: every 0.5 s of the loop the split is set to
// sqrt(B) / (sqrt(A) + sqrt(B)), clamped to [0.05, 0.95], A the OMC part's measured
// variance x time and B the part of MMLT's error that time reduces (selective.cpp Check,
// whose SELMLT_DEBUG_MMLT lines give A, B and the share; mmlt_trial.h), and the log's
// final share is the last one set. Checked
// on the decisions made, however many the machine's speed allows: the loop runs for the
// budget whatever the rate, the bootstrap for a tenth of it (a default-size one past its
// floor of 256 paths per length: 1,536 for lengths 3-8 at --max-depth 7), and the mask
// pass is 4 spp of 32x32 pixels (the paper's rule, which makes pixels hard here), so 5 s
// leave seconds of loop for updates even on a machine several times slower (5 updates
// measured here under a load of 12 on 2 cores).
TEST(Cli, SelectiveAutomaticTimeSplit) {
  std::string dir = test::TempDir();
  // The least bootstrap (256 paths per length): the default's 100,000 paths took 3.6 of the
  // 5 s on a loaded 2-core machine, and no split is measured before MMLT has mutated. The
  // bootstrap is timed too, and its first launch carries PoCL's compile of the kernel
  // (2.5 s of 5 measured under ctest -j2, leaving MMLT no mutation): a run without a split
  // is run again with twice the budget, so that the check holds at any rate.
  CliRun r;
  int updates = 0;
  double last = std::nan("");
  for (int budget = 5; budget <= 40 && updates == 0; budget *= 2) {
    r = Selmlt("render " + Spheres() + " -o " + dir + "/a.exr --width 32 --height 32 --method selective --time " +
                   std::to_string(budget) +
                    " --mask-spp 4 --mcmc-share auto --chains 512 --bootstrap 1 --max-depth 7 --mask paper --omc ibpt",
               "SELMLT_DEBUG_MMLT=1");
    ASSERT_EQ(r.code, 0) << r.err;
    ASSERT_NE(r.err.find("% of pixels are hard"), std::string::npos) << "MMLT must run for a split: " << r.err;
    for (const std::string& l : Lines(r.err)) {
      double a = 0, without = 0, now = 0, t = 0, b = 0, c = 0, bias = 0, share = 0;
      if (std::sscanf(l.c_str(), "split: OMC %lf with MMLT, %lf without; MMLT %lf at %lf s: B %lf, C %lf, bias %lf: share %lf",
                      &a, &without, &now, &t, &b, &c, &bias, &share) != 8)
        continue;
      ++updates;
      const double want = std::clamp(std::sqrt(b) / (std::sqrt(a) + std::sqrt(b)), 0.05, 0.95);
      // A and B are logged to 4 digits, the share to 3: measured |want - share| <= 3.8e-4;
      // bound 1e-3 (planted: sqrt(A) on top instead of sqrt(B) gave 0.6 off).
      EXPECT_NEAR(share, want, 1e-3) << l;
      last = share;
    }
  }
  ASSERT_GE(updates, 1) << "no automatic split in the loop, even at 40 s: " << r.err;
  EXPECT_NE(r.err.find(" auto)"), std::string::npos) << r.err;
  EXPECT_NEAR(NumberAfter(r.err, "; share "), last, 0.0051) << r.err;  // the final line's %.2f
  EXPECT_NEAR(std::atof(test::HeaderAttribute(dir + "/a.exr", "selmlt:hard_share").c_str()),
              NumberAfter(r.err, "selective: ") / 100, 1e-3);
}

// Under a sample budget the trial's clock is work (mmlt_trial.h's costs) and its checks
// fall at fixed shares of each part's target: two runs of a seed decide the same, with the
// same predicted errors, and a dropped MMLT's remaining work goes to the OMC method.
TEST(Cli, SelectiveTrialUnderSamplesDecidesTheSameEveryRun) {
  const std::string dir = test::TempDir();
  const std::string args = " --width 32 --height 32 --method selective --spp 16 --mask-spp 4 --mutations-per-pixel 16 "
                           "--max-depth 7 --mask paper --seed 3 --no-progress";
  std::string trial_line[2];
  for (int k = 0; k < 2; ++k) {
    const std::string f = dir + "/" + std::to_string(k) + ".exr";
    CliRun r = Selmlt("render " + Spheres() + " -o " + f + args);
    ASSERT_EQ(r.code, 0) << r.err;
    ASSERT_NE(r.err.find("% of pixels are hard"), std::string::npos) << "MMLT must start for a trial: " << r.err;
    for (const std::string& l : Lines(r.err))
      if (l.rfind("selective: trial of ", 0) == 0) trial_line[k] = l;
    ASSERT_FALSE(trial_line[k].empty()) << "the trial did not decide: " << r.err;
    EXPECT_NE(trial_line[k].find(" mutations/px of MMLT"), std::string::npos) << trial_line[k];
    const bool kept = trial_line[k].find("MMLT goes on") != std::string::npos;
    EXPECT_EQ(test::HeaderAttribute(f, "selmlt:mmlt_trial"), kept ? "kept" : "dropped");
    // Dropped: the mask's 4 samples, the loop's 16 and more for MMLT's work.
    if (!kept) EXPECT_GT(std::atol(test::HeaderAttribute(f, "selmlt:omc_spp").c_str()), 20) << r.err;
  }
  EXPECT_EQ(trial_line[0], trial_line[1]);
}

// An output that cannot be written is one line naming it and why, exit 2, before any
// work (no scene line, no render) and with nothing written: -o, --png and --mask-png in
// a missing directory, under a file, on a path that is a directory, in a directory where
// no file can be made (/proc: access() lets root through, the write would fail only
// after the render), and an empty name.
TEST(Cli, UnwritableOutputsFailBeforeAnyWork) {
  std::string dir = test::TempDir();
  { std::ofstream(dir + "/file") << "x"; }
  fs::create_directory(dir + "/folder");
  const std::string ok = dir + "/ok.exr";
  struct Case {
    std::string args;
    std::string error;
  };
  const std::vector<Case> cases = {
      {"-o " + dir + "/no/such/dir/a.exr", dir + "/no/such/dir/a.exr: cannot write: directory '" + dir + "/no/such/dir' does not exist"},
      {"-o " + dir + "/file/a.exr", dir + "/file/a.exr: cannot write: '" + dir + "/file' is not a directory"},
      {"-o " + dir + "/folder", dir + "/folder: cannot write: it is a directory"},
      {"-o /proc/selmlt-test.exr", "/proc/selmlt-test.exr: cannot write: cannot make a file in '/proc' ("},
      {"-o ''", "--output: no file name given"},
      {"-o " + ok + " --png /proc/selmlt-test.png", "/proc/selmlt-test.png: cannot write: cannot make a file in '/proc' ("},
      {"-o " + ok + " --method selective --mask-png " + dir + "/folder", dir + "/folder: cannot write: it is a directory"},
  };
  for (const Case& c : cases) {
    CliRun r = Selmlt("render " + CornellBox() + " --spp 1 --width 16 --height 16 " + c.args);
    EXPECT_EQ(r.code, 2) << c.args << ": " << r.err;
    EXPECT_EQ(r.err.rfind("error: " + c.error, 0), 0u) << c.args << ": " << r.err;
    EXPECT_EQ(Lines(r.err).size(), 1u) << c.args << ": " << r.err;
  }
  // Nothing written anywhere, no temporary or probe file left.
  std::vector<std::string> left;
  for (auto& e : fs::recursive_directory_iterator(dir)) left.push_back(e.path().filename().string());
  std::sort(left.begin(), left.end());
  EXPECT_EQ(left, (std::vector<std::string>{"file", "folder"}));
}

TEST(Cli, BadSceneIsOneLineNamingTheFile) {
  std::string dir = test::TempDir();
  {
    std::ofstream f(dir + "/bad.gltf");
    f << "{ not json";
  }
  CliRun r = Selmlt("render " + dir + "/bad.gltf -o " + dir + "/out.exr");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err.rfind("error: " + dir + "/bad.gltf: ", 0), 0u) << r.err;
  EXPECT_EQ(Lines(r.err).size(), 1u) << r.err;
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
  EXPECT_EQ(Selmlt("render " + CornellBox() + " -o " + dir + "/a.exr --sampler nope").code, 2);
  CliRun dev = Selmlt("render " + CornellBox() + " -o " + dir + "/a.exr --device no-such-device");
  EXPECT_EQ(dev.code, 1);
  EXPECT_EQ(dev.err, "error: no OpenCL device matches 'no-such-device' (see 'selmlt devices')\n");
  EXPECT_FALSE(fs::exists(dir + "/a.exr"));
}

// A bad choice is CLI11's one line, naming the choices (before the name is parsed).
TEST(Cli, BadChoicesNameTheChoices) {
  const std::string render = "render " + CornellBox() + " -o " + test::TempDir() + "/a.exr ";
  for (const char* want :
       {"--method: nope not in {pt,lt,ibpt,mmlt,mis,selective}", "--omc: nope not in {auto,ibpt,lt,pt}",
        "--composite: nope not in {blend,binary}", "--mmlt-light: nope not in {all,indirect}",
        "--mmlt-normalisation: nope not in {omc,bootstrap}"}) {
    const std::string option = std::string(want).substr(0, std::string(want).find(':'));
    CliRun r = Selmlt(render + option + " nope");
    EXPECT_EQ(r.code, 2) << option;
    EXPECT_EQ(Lines(r.err).at(0), want) << r.err;
  }
}

// Each choice of the settings: its name (what the CLI takes and the metadata shows) parses
// back to it, and any other name is refused with the names there are.
template <class E>
void ExpectNamesParseBack(const std::vector<std::pair<E, const char*>>& names, const char* (*name_of)(E),
                          E (*parse)(const std::string&)) {
  for (const auto& [value, name] : names) {
    EXPECT_STREQ(name_of(value), name);
    EXPECT_EQ(parse(name), value) << name;
  }
  for (const char* bad : {"", "nope", "PT", " pt"}) EXPECT_THROW(parse(bad), std::invalid_argument) << bad;
}

TEST(Settings, ChoiceNamesParseBack) {
  ExpectNamesParseBack<Method>({{Method::kPt, "pt"}, {Method::kLt, "lt"}, {Method::kIbpt, "ibpt"},
                                {Method::kMmlt, "mmlt"}, {Method::kMis, "mis"}, {Method::kSelective, "selective"}},
                               MethodName, ParseMethod);
  EXPECT_EQ(MethodNames(), (std::vector<std::string>{"pt", "lt", "ibpt", "mmlt", "mis", "selective"}));
  ExpectNamesParseBack<OmcMethod>(
      {{OmcMethod::kIbpt, "ibpt"}, {OmcMethod::kLt, "lt"}, {OmcMethod::kPt, "pt"}, {OmcMethod::kAuto, "auto"}},
      OmcMethodName, ParseOmcMethod);
  ExpectNamesParseBack<Composite>({{Composite::kBlend, "blend"}, {Composite::kBinary, "binary"}}, CompositeName,
                                  ParseComposite);
  ExpectNamesParseBack<MmltLight>({{MmltLight::kAll, "all"}, {MmltLight::kIndirect, "indirect"}}, MmltLightName,
                                  ParseMmltLight);
  ExpectNamesParseBack<MmltNormalisation>(
      {{MmltNormalisation::kBootstrap, "bootstrap"}, {MmltNormalisation::kOmc, "omc"}}, MmltNormalisationName,
      ParseMmltNormalisation);
  try {
    ParseMethod("bdpt");
    ADD_FAILURE() << "bdpt parsed";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "unknown method 'bdpt' (available: pt, lt, ibpt, mmlt, mis, selective)");
  }
}

TEST(Cli, HelpAndDevices) {
  CliRun r = Selmlt("--help");
  EXPECT_EQ(r.code, 0);
  for (const char* sub : {"render", "devices", "info", "compare"}) EXPECT_NE(r.out.find(sub), std::string::npos) << r.out;
  r = Selmlt("render --help");
  EXPECT_EQ(r.code, 0);
  for (const char* opt : {"--exposure", "--camera", "--no-progress", "--pass-size", "--small-step", "--mmlt-normalisation",
                          "--sampler TEXT:{sobol,hash}=sobol", "--omc TEXT:{auto,ibpt,lt,pt}=auto"})
    EXPECT_NE(r.out.find(opt), std::string::npos) << opt;
  // `devices`: one line per device ("  N: description"), the default marked *, a footer.
  r = Selmlt("devices");
  ASSERT_EQ(r.code, 0) << r.err;
  std::vector<std::string> lines = Lines(r.out);
  ASSERT_GE(lines.size(), 2u) << r.out;
  int marked = 0;
  for (size_t i = 0; i + 1 < lines.size(); ++i) {
    EXPECT_EQ(lines[i].find(std::to_string(i) + ": "), 2u) << lines[i];
    marked += lines[i][0] == '*';
  }
  EXPECT_EQ(marked, 1) << r.out;
  EXPECT_EQ(lines.back(), "(* = default; choose with --device INDEX|NAME or SELMLT_DEVICE)");
  // The mark follows SELMLT_DEVICE, as a render's device does; one that names no device
  // marks none and says so.
  const int last = int(lines.size()) - 2;
  r = Selmlt("devices", "SELMLT_DEVICE=" + std::to_string(last));
  ASSERT_EQ(r.code, 0) << r.err;
  lines = Lines(r.out);
  ASSERT_EQ(int(lines.size()) - 2, last) << r.out;
  for (int i = 0; i <= last; ++i) EXPECT_EQ(lines[size_t(i)][0] == '*', i == last) << r.out;
  r = Selmlt("devices", "SELMLT_DEVICE=no-such-device");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.find('*'), r.out.find("(* = default") + 1) << r.out;  // the footer's only
  EXPECT_EQ(r.err, "warning: SELMLT_DEVICE=no-such-device: no OpenCL device matches 'no-such-device' (see 'selmlt devices')\n");
}

// `info` on stdout: the counts, the camera and the features of known scenes.
TEST(Cli, InfoDescribesTheScene) {
  CliRun r = Selmlt("info " + CornellBox());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  for (const char* want : {"triangles:  36\n", "materials:  4\n", "objects:    6\n",
                           "bounds:     (-0.5, 0, -0.5) - (0.5, 1, 0.5)\n",
                           "lights:     2 (2 emissive triangles, 0 punctual, 0 environment)\n",
                           "camera:     glTF at (0, 0.5, 1.92) looking (0, 0, -1), 512x512, yfov 39.53 deg\n",
                           "material 1: red base (0.63 0.065 0.05) metallic 0 roughness 1", "features:   specular\n",
                           "kernel variant: -DSL_FEATURE_SPECULAR -DSL_LAMBERTIAN_ONLY\n"})
    EXPECT_NE(r.out.find(want), std::string::npos) << want << " missing from:\n" << r.out;
  EXPECT_EQ(r.out.find("light tracing:"), std::string::npos) << "no purely specular material in the box";
  r = Selmlt("info " + Spheres());
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* want : {"triangles:  2188\n", "features:   transmission specular metal\n",
                           "light tracing: 2 purely specular material(s)"})
    EXPECT_NE(r.out.find(want), std::string::npos) << want << " missing from:\n" << r.out;
  // A scene with no emitter: refused, and lit by --env-white.
  std::string dir = test::TempDir();
  test::MiniGltf q = test::Quad();
  q.material = R"({"name":"grey"})";
  const std::string dark = test::Write(dir, "dark.gltf", q.Json());
  r = Selmlt("info --env-white " + dark);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("lights:     1 (0 emissive triangles, 0 punctual, 1 environment)\n"), std::string::npos) << r.out;
  EXPECT_EQ(Selmlt("info " + dark).code, 2);
}

// `compare` of images whose errors are known: test 0.25 (and 0.75) against a reference
// of 0.5, a checkerboard whose 2x2 blocks average to the reference; refusals: images of
// different sizes, a missing file, a block larger than the images; --mask's two classes.
TEST(Cli, CompareReportsTheErrorOfKnownImages) {
  std::string dir = test::TempDir();
  Image ref(4, 4), flat(4, 4), checker(4, 4), small(2, 2);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x)
      for (int c = 0; c < 3; ++c) {
        ref.at(x, y, c) = 0.5f;
        flat.at(x, y, c) = 0.25f;
        checker.at(x, y, c) = (x + y) % 2 ? 0.75f : 0.25f;
      }
  WriteExr(dir + "/ref.exr", {{"", ref, {}}});
  WriteExr(dir + "/flat.exr", {{"", flat, {}}});
  WriteExr(dir + "/checker.exr", {{"", checker, {}}});
  WriteExr(dir + "/small.exr", {{"", small, {}}});
  // relMSE = d^2 / (r^2 + 0.01), MSE = d^2, LDR: sRGB 8-bit 137 against 188, ratio 0.5.
  CliRun r = Selmlt("compare " + dir + "/flat.exr " + dir + "/ref.exr");
  ASSERT_EQ(r.code, 0) << r.err;
  const double rel = 0.0625 / 0.26, ldr = double((188 - 137) * (188 - 137));
  EXPECT_NEAR(NumberAfter(r.out, "relMSE "), rel, 1e-5 * rel) << r.out;  // printed to 6 digits
  EXPECT_NEAR(NumberAfter(r.out, "\nMSE "), 0.0625, 1e-7) << r.out;
  EXPECT_NEAR(NumberAfter(r.out, "LDR_MSE "), ldr, 1e-6 * ldr) << r.out;
  EXPECT_NEAR(NumberAfter(r.out, "mean_ratio "), 0.5, 1e-6) << r.out;
  // The checkerboard: the same error everywhere (0.25 either way), none after 2x2 blocks.
  r = Selmlt("compare " + dir + "/checker.exr " + dir + "/ref.exr");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NEAR(NumberAfter(r.out, "relMSE "), rel, 1e-5 * rel) << r.out;
  EXPECT_NEAR(NumberAfter(r.out, "mean_ratio "), 1.0, 1e-6) << r.out;
  r = Selmlt("compare " + dir + "/checker.exr " + dir + "/ref.exr --block 2");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(NumberAfter(r.out, "relMSE "), 0.0) << r.out;
  EXPECT_EQ(NumberAfter(r.out, "LDR_MSE "), 0.0) << r.out;

  r = Selmlt("compare " + dir + "/small.exr " + dir + "/ref.exr");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "error: " + dir + "/small.exr is 2x2 but " + dir + "/ref.exr is 4x4: compare needs images of one size\n");
  r = Selmlt("compare " + dir + "/flat.exr " + dir + "/missing.exr");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err.rfind("error: " + dir + "/missing.exr: cannot open: ", 0), 0u) << r.err;
  EXPECT_EQ(Lines(r.err).size(), 1u) << r.err;
  r = Selmlt("compare " + dir + "/flat.exr " + dir + "/ref.exr --block 5");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "error: --block 5 is larger than the images (4x4)\n");
  EXPECT_EQ(r.out, "");

  // --mask: a selective render's alpha layer splits the pixels. The left half hard, where
  // the test is the reference; the right half easy, where it is 0.25: all the error there.
  Image alpha(4, 4, 1), half = flat;
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 2; ++x) {
      alpha.at(x, y, 0) = 1.0f;
      for (int c = 0; c < 3; ++c) half.at(x, y, c) = 0.5f;
    }
  for (int y = 0; y < 4; ++y)
    for (int x = 2; x < 4; ++x) alpha.at(x, y, 0) = 0.1f;
  WriteExr(dir + "/half.exr", {{"", half, {}}});
  WriteExr(dir + "/mask.exr", {{"", ref, {}}, {"alpha", alpha, {}}});
  r = Selmlt("compare " + dir + "/half.exr " + dir + "/ref.exr --mask " + dir + "/mask.exr");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NEAR(NumberAfter(r.out, "relMSE "), rel / 2, 1e-5 * rel) << r.out;
  EXPECT_EQ(NumberAfter(r.out, "hard_pixels "), 8.0) << r.out;
  EXPECT_EQ(NumberAfter(r.out, "hard_relMSE "), 0.0) << r.out;
  EXPECT_EQ(NumberAfter(r.out, "hard_mean_ratio "), 1.0) << r.out;
  EXPECT_EQ(NumberAfter(r.out, "easy_pixels "), 8.0) << r.out;
  EXPECT_NEAR(NumberAfter(r.out, "easy_relMSE "), rel, 1e-5 * rel) << r.out;
  EXPECT_NEAR(NumberAfter(r.out, "easy_relMSE_share "), 1.0, 1e-4) << r.out;
  EXPECT_NEAR(NumberAfter(r.out, "easy_LDR_MSE "), ldr, 1e-6 * ldr) << r.out;
  EXPECT_NEAR(NumberAfter(r.out, "easy_mean_ratio "), 0.5, 1e-6) << r.out;
  // A file with no alpha layer, or of another size: one line, exit 2.
  r = Selmlt("compare " + dir + "/half.exr " + dir + "/ref.exr --mask " + dir + "/ref.exr");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "error: " + dir + "/ref.exr: has no layer 'alpha'\n");
  WriteExr(dir + "/small-mask.exr", {{"", small, {}}, {"alpha", Image(2, 2, 1), {}}});
  r = Selmlt("compare " + dir + "/half.exr " + dir + "/ref.exr --mask " + dir + "/small-mask.exr");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.err, "error: " + dir + "/small-mask.exr is 2x2 but " + dir + "/half.exr is 4x4: --mask needs images of one size\n");
}

// Signals (README): Ctrl-C ends the current launch and writes the image so far, exit
// 130; a second signal quits at once. A render of ten minutes, signalled once its mask
// is made (the selective method's line: the loop has begun). The second run's stderr
// pipe is full when its signals come, so the first one's stop is held at its first line
// on stderr, before the image is written; only quitting at once ends it, and nothing is
// written. Planted: a second signal that only sets the stop flag again let it write the
// image as soon as the test read its stderr.
TEST(Cli, FirstSignalWritesTheImageSecondQuitsAtOnce) {
  std::string dir = test::TempDir();
  for (int signals : {1, 2}) {
    const std::string out = dir + "/s" + std::to_string(signals) + ".exr";
    PipedSelmlt p({"render", CornellBox(), "-o", out, "--method", "selective", "--lambertian-omc", "--time", "600",
                   "--mask-spp", "2", "--width", "16", "--height", "16", "--no-progress"});
    ASSERT_TRUE(p.Started());
    ASSERT_TRUE(p.WaitForText("selective: no hard pixel in the mask", 300)) << p.Text();
    if (signals == 2) p.Fill();
    p.Signal(SIGINT);
    ASSERT_TRUE(p.WaitDelivered(SIGINT, 300));
    if (signals == 2) p.Signal(SIGINT);
    // Generous: either way it ends within a pass of 0.2 s.
    const int code = p.Wait(300);
    EXPECT_EQ(code, 130) << signals << " signal(s): " << p.Text();
    if (signals == 1) {
      EXPECT_NE(p.Text().find("(interrupted)"), std::string::npos) << p.Text();
      EXPECT_NE(p.Text().find("wrote " + out), std::string::npos) << p.Text();
      EXPECT_EQ(test::HeaderAttribute(out, "selmlt:interrupted"), "yes");
      EXPECT_GE(std::atol(test::HeaderAttribute(out, "selmlt:omc_spp").c_str()), 2);
    } else {
      EXPECT_FALSE(fs::exists(out)) << "the second signal let the image be written";
    }
  }
  // No temporary file of either run left.
  std::vector<std::string> left;
  for (auto& e : fs::directory_iterator(dir)) left.push_back(e.path().filename().string());
  std::sort(left.begin(), left.end());
  EXPECT_EQ(left, (std::vector<std::string>{"s1.exr"}));
}

// A second signal while an image is being written: the process quits at once and its
// temporary file goes with it (RemovePartialImageFile). The checkpoint's temporary file
// (".NAME.tmp-PID-0.exr", image_io.cpp) is made a FIFO before selmlt starts; the test
// opens it for reading but never reads, so the first checkpoint's write starts (its
// bytes arrive) and then blocks with the file half-written. Planted: the handler without
// the removal left the temporary file.
TEST(Cli, SecondSignalDuringAWriteLeavesNoTemporaryFile) {
  std::string dir = test::TempDir();
  const std::string out = dir + "/w.exr";
  // 128x128 and its layers: some 500 KB of EXR, far more than a FIFO holds.
  PipedSelmlt p({"render", CornellBox(), "-o", out, "--checkpoint", "0.2", "--time", "600", "--width", "128",
                 "--height", "128", "--no-progress"},
                true);
  ASSERT_TRUE(p.Started());
  const std::string tmp = dir + "/.w.exr.tmp-" + std::to_string(p.Pid()) + "-0.exr";
  ASSERT_EQ(::mkfifo(tmp.c_str(), 0600), 0) << tmp;
  p.Open();
  // O_NONBLOCK: the open returns at once; selmlt's own open of the FIFO then succeeds.
  const int fifo = ::open(tmp.c_str(), O_RDONLY | O_NONBLOCK);
  ASSERT_GE(fifo, 0);
  pollfd pf{fifo, POLLIN, 0};
  bool writing = false;
  for (int waited = 0; !writing && waited < 300000; waited += 10) writing = ::poll(&pf, 1, 10) > 0 && (pf.revents & POLLIN);
  ASSERT_TRUE(writing) << "no checkpoint began: " << p.Text();
  p.Signal(SIGINT);
  ASSERT_TRUE(p.WaitDelivered(SIGINT, 300));
  p.Signal(SIGINT);
  const int code = p.Wait(300);
  ::close(fifo);
  EXPECT_EQ(code, 130) << p.Text();
  EXPECT_FALSE(fs::exists(fs::symlink_status(tmp))) << "the half-written temporary file was left";
  EXPECT_FALSE(fs::exists(out));
}

// --env: a map lights a scene that has no emitter of its own (info lists the feature); a
// map that cannot serve is one line naming it and the problem, exit 2, before any render
// and with nothing written; the map's options need --env, which excludes --env-white.
TEST(Cli, EnvironmentMapsAndTheirRefusals) {
  const std::string dir = test::TempDir();
  // Float EXRs written by OpenImageIO itself (WriteExr writes NaN as 0).
  auto map = [&](const std::string& name, int w, int h, float value, float odd) {
    std::vector<float> px(size_t(w) * h * 3, value);
    px[5] = odd;
    auto out = OIIO::ImageOutput::create(dir + "/" + name);
    OIIO::ImageSpec spec(w, h, 3, OIIO::TypeDesc::FLOAT);
    EXPECT_TRUE(out && out->open(dir + "/" + name, spec) && out->write_image(OIIO::TypeDesc::FLOAT, px.data()) &&
                out->close());
    return dir + "/" + name;
  };
  test::MiniGltf g = test::Quad();
  g.material = R"({"name":"grey","pbrMetallicRoughness":{"baseColorFactor":[0.5,0.5,0.5,1]}})";
  const std::string scene = test::Write(dir, "dark.gltf", g.Json());
  const std::string base = "render " + scene + " --spp 2 --width 8 --height 8 --no-progress -o " + dir + "/out.exr";

  CliRun r = Selmlt(base);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("pass --env FILE or --env-white"), std::string::npos) << r.err;
  r = Selmlt(base + " --env " + map("sky.exr", 16, 8, 0.5f, 2.0f) + " --env-strength 2 --env-rotate 45");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir + "/out.exr"));
  fs::remove(dir + "/out.exr");
  r = Selmlt("info " + scene + " --env " + dir + "/sky.exr");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("environment_map"), std::string::npos) << r.out;

  const struct {
    std::string path, needle;
  } bad[] = {
      {dir + "/none.exr", "none.exr: cannot open"},
      {map("wide.exr", 12, 4, 0.5f, 0.5f), "wide.exr: is 12x4, not an equirectangular image twice as wide as high"},
      {map("nan.exr", 16, 8, 0.5f, std::nanf("")), "nan.exr: texel (1, 0) is not finite"},
      {map("negative.exr", 16, 8, 0.5f, -1.0f), "negative.exr: texel (1, 0) is negative"},
      {map("black.exr", 16, 8, 0.0f, 0.0f), "black.exr: black (no texel sends light)"},
  };
  for (const auto& b : bad) {
    r = Selmlt(base + " --env " + b.path);
    EXPECT_EQ(r.code, 2) << b.path << ": " << r.err;
    EXPECT_NE(r.err.find("error: environment map " + dir), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(b.needle), std::string::npos) << r.err;
    EXPECT_EQ(Lines(r.err).size(), 1u) << r.err;
    EXPECT_FALSE(fs::exists(dir + "/out.exr")) << b.path;
  }
  // Values no texel can take: a strength that overflows a texel, a turn that is not finite.
  r = Selmlt(base + " --env " + dir + "/sky.exr --env-strength 3e38");  // 0.5 x 3e38 is a float, 2 x 3e38 is not
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("sky.exr: strength "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("makes texel (1, 0) infinite"), std::string::npos) << r.err;
  r = Selmlt(base + " --env " + dir + "/sky.exr --env-rotate nan");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_EQ(Lines(r.err).size(), 1u) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/out.exr"));
  EXPECT_EQ(Selmlt(base + " --env-strength 2").code, 2);
  EXPECT_EQ(Selmlt(base + " --env " + dir + "/sky.exr --env-white").code, 2);
}
