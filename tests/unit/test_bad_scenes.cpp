// Malformed scenes through the command line (issue 6, "Bad input"): `selmlt info` and
// `selmlt render` refuse each with exit code 2 and exactly one line on stderr naming the
// file and the problem, and render writes no output file (nor a temporary one). Scenes
// that can be repaired load with one warning line per kind of repair.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "mini_gltf.h"
#include "test_support.h"

namespace selmlt {
namespace {

namespace fs = std::filesystem;
using test::MiniGltf;
using test::Quad;
using test::Write;

struct CliResult {
  int code;
  std::vector<std::string> err;  // stderr lines
};

CliResult Selmlt(const std::string& args, const std::string& errfile) {
  const std::string cmd = test::SelmltBinary() + " " + args + " >/dev/null 2>" + errfile;
  const int st = std::system(cmd.c_str());
  std::ifstream f(errfile);
  CliResult r{WIFEXITED(st) ? WEXITSTATUS(st) : -1, {}};
  for (std::string line; std::getline(f, line);) r.err.push_back(line);
  fs::remove(errfile);
  return r;
}

std::string Joined(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) s += l + "\n";
  return s;
}

struct BadScene {
  const char* name;
  const char* needle;  // part of the problem the message must say
  // Writes the scene (and anything beside it) into dir; returns its path.
  std::function<std::string(const std::string& dir)> make;
};

MiniGltf WithCamera(const std::string& yfov) {
  MiniGltf g = Quad();
  g.top = R"("cameras":[{"type":"perspective","perspective":{"yfov":)" + yfov + R"(,"znear":0.1}}],)";
  g.scene_nodes = "[0,1]";
  g.extra_nodes = R"(,{"camera":0,"translation":[0.5,0.5,3]})";
  return g;
}

const BadScene kBadScenes[] = {
    {"InvalidJson", "parse error at line 1, column 13", [](const std::string& d) { return Write(d, "s.gltf", "{\"asset\": [ oops"); }},
    {"TruncatedGlb", "truncated glTF binary",
     [](const std::string& d) {
       MiniGltf g = Quad();
       g.no_uri = true;
       std::string glb = test::Glb(g.Json(), g.Bin());
       return Write(d, "s.glb", glb.substr(0, glb.size() - 13));
     }},
    {"MissingBuffer", "missing.bin",
     [](const std::string& d) {
       MiniGltf g = Quad();
       g.buffer_uri = "missing.bin";
       return Write(d, "s.gltf", g.Json());
     }},
    // tinygltf's words for a data URI shorter than its byteLength (the line then quotes
    // the whole URI: a clearer message is src/scene's to give).
    {"ShortBuffer", "Failed to decode 'uri' : data:application/octet-stream;base64,",
     [](const std::string& d) {
       MiniGltf g = Quad();
       g.buffer_length = 4096;
       return Write(d, "s.gltf", g.Json());
     }},
    {"AccessorOutOfRange", "accessor 0 reads past the end of buffer view 0",
     [](const std::string& d) {
       MiniGltf g = Quad();
       g.position_count = 40;
       return Write(d, "s.gltf", g.Json());
     }},
    {"IndexPastVertexCount", "index 9 past vertex count 4",
     [](const std::string& d) {
       MiniGltf g = Quad();
       g.indices = {0, 1, 2, 0, 2, 9};
       return Write(d, "s.gltf", g.Json());
     }},
    {"MissingTexture", "refers to texture 2 which does not exist",
     [](const std::string& d) {
       MiniGltf g = Quad();
       g.material = R"({"emissiveFactor":[1,1,1],"pbrMetallicRoughness":{"baseColorTexture":{"index":2}}})";
       return Write(d, "s.gltf", g.Json());
     }},
    {"UnreadableImage", "garbage.png",
     [](const std::string& d) {
       Write(d, "garbage.png", "\x89PNG but not really");
       MiniGltf g = Quad();
       g.material = R"({"emissiveFactor":[1,1,1],"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}})";
       g.top = R"("images":[{"uri":"garbage.png"}],"textures":[{"source":0}],)";
       return Write(d, "s.gltf", g.Json());
     }},
    {"UnknownRequiredExtension", "requires unsupported extension KHR_draco_mesh_compression",
     [](const std::string& d) {
       MiniGltf g = Quad();
       g.top = R"("extensionsUsed":["KHR_draco_mesh_compression"],"extensionsRequired":["KHR_draco_mesh_compression"],)";
       return Write(d, "s.gltf", g.Json());
     }},
    {"NodeCycle", "node cycle through node 0",
     [](const std::string& d) {
       MiniGltf g = Quad();
       g.node = R"({"mesh":0,"children":[1]})";
       g.extra_nodes = R"(,{"children":[0]})";
       return Write(d, "s.gltf", g.Json());
     }},
    {"ZeroFov", "camera 0 has invalid yfov",
     [](const std::string& d) { return Write(d, "s.gltf", WithCamera("0").Json()); }},
    {"NegativeFov", "camera 0 has invalid yfov",
     [](const std::string& d) { return Write(d, "s.gltf", WithCamera("-0.7").Json()); }},
    {"NoTriangles", "no triangles",
     [](const std::string& d) {
       MiniGltf g = Quad();
       g.prim_extra = R"(,"mode":1)";  // lines only
       return Write(d, "s.gltf", g.Json());
     }},
    {"NoEmitter", "no emitter",
     [](const std::string& d) {
       MiniGltf g = Quad();
       g.material = R"({"name":"grey"})";
       return Write(d, "s.gltf", g.Json());
     }},
    {"AbsurdAccessorCount", "over the 2^28 limit",
     [](const std::string& d) {
       MiniGltf g = Quad();
       g.position_count = 1l << 30;
       return Write(d, "s.gltf", g.Json());
     }},
    {"AbsurdNodeInstances", "node instances (absurd size)",
     [](const std::string& d) {
       MiniGltf g = Quad();
       g.node = R"({"children":[1,1]})";
       for (int i = 1; i < 60; ++i)
         g.extra_nodes += ",{\"children\":[" + std::to_string(i + 1) + "," + std::to_string(i + 1) + "]}";
       g.extra_nodes += R"(,{"mesh":0})";
       return Write(d, "s.gltf", g.Json());
     }},
    {"AbsurdAspectRatio", "over the 16384 limit",
     [](const std::string& d) {
       MiniGltf g = WithCamera("0.8");
       g.top = R"("cameras":[{"type":"perspective","perspective":{"yfov":0.8,"aspectRatio":1e-9,"znear":0.1}}],)";
       return Write(d, "s.gltf", g.Json());
     }},
};

class BadSceneCli : public ::testing::TestWithParam<BadScene> {};

// One line: "error: PATH: PROBLEM".
void ExpectOneErrorLine(const CliResult& r, const std::string& path, const std::string& needle,
                        const std::string& what) {
  EXPECT_EQ(r.code, 2) << what << ":\n" << Joined(r.err);
  ASSERT_EQ(r.err.size(), 1u) << what << ":\n" << Joined(r.err);
  EXPECT_EQ(r.err[0].rfind("error: " + path + ": ", 0), 0u) << what << ": " << r.err[0];
  EXPECT_NE(r.err[0].find(needle), std::string::npos) << what << ": " << r.err[0];
  EXPECT_GT(r.err[0].size(), ("error: " + path + ": ").size()) << what << ": no problem said";
}

TEST_P(BadSceneCli, RefusedWithExitCode2OneLineAndNoOutput) {
  const BadScene& c = GetParam();
  const std::string dir = test::TempDir();
  const std::string path = c.make(dir);
  std::set<fs::path> before;
  for (const auto& e : fs::directory_iterator(dir)) before.insert(e.path());
  const std::string errfile = test::TempDir() + "/stderr.txt";

  ExpectOneErrorLine(Selmlt("info " + path, errfile), path, c.needle, "info");
  const std::string out = dir + "/out.exr", png = dir + "/out.png";
  ExpectOneErrorLine(Selmlt("render " + path + " -o " + out + " --png " + png +
                                " --spp 1 --no-progress",
                            errfile),
                     path, c.needle, "render");
  // Nothing written beside the scene: no image, no temporary file.
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_TRUE(before.count(e.path())) << "render wrote " << e.path();
}

INSTANTIATE_TEST_SUITE_P(Issue6, BadSceneCli, ::testing::ValuesIn(kBadScenes),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(BadSceneCli, NoEmitterLoadsWithEnvWhite) {
  const std::string dir = test::TempDir();
  MiniGltf g = Quad();
  g.material = R"({"name":"grey"})";
  const std::string path = Write(dir, "dark.gltf", g.Json());
  CliResult r = Selmlt("info --env-white " + path, dir + "/err.txt");
  EXPECT_EQ(r.code, 0) << Joined(r.err);
  for (const auto& l : r.err) EXPECT_EQ(l.find("error"), std::string::npos) << l;
}

// Every repair at once: each kind of repair is said in exactly one warning line, with
// its count, and the scene loads.
TEST(BadSceneCli, RepairsSayWhatAndHowManyOnceEach) {
  const std::string dir = test::TempDir();
  MiniGltf g = Quad();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  // Vertices 0-3 the quad, 4 NaN, 5 infinite; triangles: the quad, 2 with bad vertices,
  // 2 degenerate (emissive: the material glows).
  g.positions = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, nan, 0, 0, 0, inf, 0};
  g.indices = {0, 1, 2, 0, 2, 3, 0, 1, 4, 5, 2, 3, 0, 0, 1, 2, 2, 2};
  // Normals: vertex 0 zero, vertex 1 of length 3, the rest fine.
  g.normals = {0, 0, 0, 0, 0, 3, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
  g.material = R"({"emissiveFactor":[2,-1,1],"pbrMetallicRoughness":{"roughnessFactor":7}})";
  const std::string path = Write(dir, "repair.gltf", g.Json());
  CliResult r = Selmlt("info " + path, dir + "/err.txt");
  ASSERT_EQ(r.code, 0) << Joined(r.err);
  const std::vector<std::string> expected = {
      "warning: dropped 2 triangle(s) with NaN or infinite vertices",
      "warning: dropped 2 degenerate (zero-area) triangle(s), 2 of them emissive",
      "warning: replaced 1 zero or NaN vertex normal(s) by the geometric normal",
      "warning: normalised 1 vertex normal(s) that were not of unit length",
      "warning: clamped 2 out-of-range material values",
  };
  for (const std::string& w : expected) {
    int n = 0;
    for (const auto& l : r.err) n += l.rfind(w, 0) == 0;
    EXPECT_EQ(n, 1) << w << "\n" << Joined(r.err);
  }
  for (const auto& l : r.err) EXPECT_EQ(l.find("error"), std::string::npos) << l;
}

}  // namespace
}  // namespace selmlt
