// MMLT chains at the kernel level (kernels/mmlt.cl, kernels/sampling/source_pss.h):
//  - a chain's start state is its bootstrap path, replayed from the stored hash numbers;
//  - after many lazy mutations (large and small steps, rejections restored from backups),
//    the coordinate values a chain holds, fed through the plain array source, rebuild
//    exactly the path the chain believes it is at: nothing in the path code draws a
//    number from anywhere but the sample source, and rejection leaves no trace;
//  - every chain's state stays finite and non-negative;
//  - the two coordinate layouts (a chain's coordinates together, or the chains of a length
//    interleaved: MmltChain.coord_step) run exactly the same chains.
#include <gtest/gtest.h>

#include <selmlt/scene.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "accel/bvh.h"
#include "cl/program.h"
#include "render/device_scene.h"
#include "test_support.h"

using namespace selmlt;

namespace {

struct ChainRun {
  std::vector<float> bootstrap;   // targets of the bootstrap paths
  std::vector<MmltChain> started;  // chains after mmlt_start
  std::vector<MmltChain> mutated;  // after the mutations
  std::vector<sl_float4> replayed;  // (contribution, pixel) rebuilt from the coordinates
};

ChainRun RunChains(const std::string& path, int max_depth, int per_length, unsigned mutations, float large_step,
                   bool interleave) {
  LoadOptions lo;
  lo.width = 48;
  lo.height = 48;
  Scene scene = LoadScene(path, lo);
  scene.globals.max_depth = max_depth;
  Bvh bvh = BuildBvh(scene.triangles);
  ApplyBvhOrder(scene, bvh);
  DeviceContext dc(ChooseDevice(""));
  DeviceScene ds = UploadScene(dc, scene, bvh);
  // The renderer's options (session.cpp): the hash and PSS programs are those of an MMLT render of the scene, compiled once.
  const std::string feat = FeatureDefines(scene.features) + " -cl-mad-enable -cl-unsafe-math-optimizations";
  const size_t pixels = 48 * 48;
  auto buf = [&](size_t bytes) { return cl::Buffer(dc.context, CL_MEM_READ_WRITE, bytes); };
  std::vector<float> ones(2 * pixels, 1.0f);
  // Two planes (indirect, direct lengths) of importance 1.
  cl::Buffer importance(dc.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, pixels * 8, ones.data());
  const int min_length = 1, num_lengths = max_depth + 1;
  const unsigned seed = 17;
  ChainRun run;

  // Bootstrap.
  const unsigned nboot = 2048 * num_lengths;
  cl::Program hash = BuildProgram(dc, "mmlt.cl", feat + " -DSL_SOURCE_HASH");
  cl::Kernel boot(hash, "mmlt_bootstrap");
  cl::Buffer bout = buf(nboot * 4);
  int a = ds.SetArgs(boot);
  boot.setArg(a++, importance);
  boot.setArg(a++, bout);
  boot.setArg(a++, cl_int(min_length));
  boot.setArg(a++, cl_int(num_lengths));
  boot.setArg(a++, cl_uint(seed));
  boot.setArg(a++, cl_uint(0));
  boot.setArg(a++, cl_uint(nboot));
  dc.queue.enqueueNDRangeKernel(boot, cl::NullRange, cl::NDRange(nboot));
  run.bootstrap.resize(nboot);
  dc.queue.enqueueReadBuffer(bout, CL_TRUE, 0, nboot * 4, run.bootstrap.data());

  // Up to `per_length` chains per length, each on a bootstrap path that carries light.
  std::vector<MmltChain> chains;
  int offset = 0;
  for (int n = min_length; n < min_length + num_lengths; ++n) {
    int taken = 0;
    for (unsigned i = n - min_length; i < nboot && taken < per_length; i += num_lengths) {
      if (!(run.bootstrap[i] > 0)) continue;
      MmltChain ch{};
      ch.length = n;
      ch.bootstrap_index = i;
      ch.key = sl_path_key(seed, unsigned(chains.size()), 99);
      chains.push_back(ch);
      ++taken;
    }
    const int per_chain = SL_NUM_STREAMS * sl_pss_stride(n);
    for (int j = 0; j < taken; ++j) {
      MmltChain& ch = chains[chains.size() - taken + j];
      ch.coord_offset = offset + (interleave ? j : j * per_chain);
      ch.coord_step = interleave ? taken : 1;
    }
    offset += taken * per_chain;
  }
  const int num = int(chains.size());
  cl::Buffer cb(dc.context, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, chains.size() * sizeof(MmltChain), chains.data());
  cl::Buffer coords = buf(size_t(offset) * sizeof(PssCoord));
  cl::Program pss = BuildProgram(dc, "mmlt.cl", feat + " -DSL_SOURCE_PSS");
  cl::Kernel start(pss, "mmlt_start");
  a = ds.SetArgs(start);
  start.setArg(a++, cb);
  start.setArg(a++, coords);
  start.setArg(a++, importance);
  start.setArg(a++, cl_uint(seed));
  start.setArg(a++, cl_int(num));
  dc.queue.enqueueNDRangeKernel(start, cl::NullRange, cl::NDRange(num));
  run.started.resize(num);
  dc.queue.enqueueReadBuffer(cb, CL_TRUE, 0, num * sizeof(MmltChain), run.started.data());

  // Mutations (splat scale 0: the film is not looked at here).
  std::vector<float> scale(num_lengths + min_length, 0.0f), duty(num_lengths + min_length, 1.0f);
  cl::Buffer sb(dc.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, scale.size() * 4, scale.data());
  cl::Buffer db(dc.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, duty.size() * 4, duty.data());
  cl::Buffer mb(dc.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, scale.size() * 4, scale.data());  // no MIS
  cl::Buffer sd = buf(pixels * 16), si = buf(pixels * 16);
  cl::Kernel mutate(pss, "mmlt_mutate");
  a = ds.SetArgs(mutate);
  for (cl::Buffer* b : {&cb, &coords, &importance, &sb, &db, &mb, &sd, &si, &sd, &si}) mutate.setArg(a++, *b);
  mutate.setArg(a++, cl_int(num));
  mutate.setArg(a++, cl_uint(mutations));
  mutate.setArg(a++, cl_float(large_step));
  mutate.setArg(a++, cl_float(1.0f / 64));
  dc.queue.enqueueNDRangeKernel(mutate, cl::NullRange, cl::NDRange(num));
  run.mutated.resize(num);
  dc.queue.enqueueReadBuffer(cb, CL_TRUE, 0, num * sizeof(MmltChain), run.mutated.data());

  // Replay the coordinate values through the array source.
  std::vector<PssCoord> pc(offset);
  dc.queue.enqueueReadBuffer(coords, CL_TRUE, 0, size_t(offset) * sizeof(PssCoord), pc.data());
  std::vector<float> values(offset);
  for (int i = 0; i < offset; ++i) values[i] = pc[i].value;
  cl::Buffer ub(dc.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, size_t(offset) * 4, values.data());
  cl::Buffer rb = buf(num * 16);
  cl::Program arr = BuildProgram(dc, "mmlt.cl", feat + " -DSL_SOURCE_ARRAY");
  cl::Kernel replay(arr, "mmlt_replay");
  a = ds.SetArgs(replay);
  replay.setArg(a++, ub);
  replay.setArg(a++, cb);
  replay.setArg(a++, cl_int(num));
  replay.setArg(a++, rb);
  dc.queue.enqueueNDRangeKernel(replay, cl::NullRange, cl::NDRange(num));
  run.replayed.resize(num);
  dc.queue.enqueueReadBuffer(rb, CL_TRUE, 0, num * 16, run.replayed.data());
  return run;
}

bool Close(float a, float b) { return std::fabs(a - b) <= 1e-4f * std::max(std::fabs(a), std::fabs(b)) + 1e-12f; }

void CheckReplay(const std::string& path, int max_depth, bool interleave) {
  ChainRun r = RunChains(path, max_depth, 24, 400, 0.3f, interleave);
  const size_t num = r.started.size();
  ASSERT_GT(num, size_t(6 * max_depth)) << path << ": too few bootstrap paths carry light";
  // The start state is the bootstrap path: same target. Different programs may round
  // differently (contraction into fma), so to 1e-4 relative.
  size_t start_ok = 0;
  for (const MmltChain& ch : r.started) start_ok += Close(ch.current.w, r.bootstrap[ch.bootstrap_index]);
  EXPECT_EQ(start_ok, num) << path;

  size_t replay_ok = 0, moved = 0, finite = 0;
  double large_p = 0, large_a = 0, small_p = 0, small_a = 0;
  for (size_t c = 0; c < num; ++c) {
    const MmltChain& ch = r.mutated[c];
    const sl_float4& rp = r.replayed[c];
    bool same = int(rp.w) == ch.pixel && Close(rp.x, ch.current.x) && Close(rp.y, ch.current.y) &&
                Close(rp.z, ch.current.z);
    if (!same && c - replay_ok < 5)
      ADD_FAILURE() << path << ": chain " << c << " (length " << ch.length << ") is at pixel " << ch.pixel << " ("
                    << ch.current.x << ", " << ch.current.y << ", " << ch.current.z << "); its coordinates make pixel "
                    << rp.w << " (" << rp.x << ", " << rp.y << ", " << rp.z << ")";
    replay_ok += same;
    moved += ch.pixel != r.started[c].pixel;
    finite += std::isfinite(ch.current.x) && std::isfinite(ch.current.y) && std::isfinite(ch.current.z) &&
              std::isfinite(ch.current.w) && ch.current.x >= 0 && ch.current.y >= 0 && ch.current.z >= 0 &&
              ch.current.w > 0 && std::isfinite(ch.large_sum) && ch.large_sum >= 0;
    EXPECT_EQ(ch.large_proposed + ch.small_proposed, 400u);
    EXPECT_EQ(ch.iteration, ch.large_accepted + ch.small_accepted);  // the clock counts acceptances
    large_p += ch.large_proposed;
    large_a += ch.large_accepted;
    small_p += ch.small_proposed;
    small_a += ch.small_accepted;
  }
  std::printf("%s: %zu chains; replayed %zu; moved %zu; acceptance large %.3f small %.3f; large-step share %.4f of %.0f\n",
              path.c_str(), num, replay_ok, moved, large_a / large_p, small_a / small_p, large_p / (large_p + small_p),
              large_p + small_p);
  EXPECT_EQ(replay_ok, num) << path;
  EXPECT_EQ(finite, num) << path;
  // The chains did move: the check above is not about chains that never left home.
  EXPECT_GT(moved, num / 2) << path;
  EXPECT_GT(small_a / small_p, 0.2) << path;
  EXPECT_GT(large_a, 0) << path;
  // Each proposal is large with probability 0.3 (measured 0.3000, 0.2985): 5 binomial sigma of the proposals.
  EXPECT_NEAR(large_p / (large_p + small_p), 0.3, 5 * std::sqrt(0.3 * 0.7 / (large_p + small_p))) << path;
}

}  // namespace

TEST(MmltChains, StatesReplayThroughTheArraySourceCornellBoxSphere) {
  CheckReplay(test::SharedDir() + "/scenes/conv-CornellBox-Sphere/CornellBox-Sphere.gltf", 8, false);
}

TEST(MmltChains, StatesReplayThroughTheArraySourceGlassTorus) {
  CheckReplay(test::SourceDir() + "/scenes/glass-torus/glass-torus.gltf", 6, false);
}

// The interleaved layout: the replay holds there too, and every chain ends in exactly the
// state it reaches with its coordinates together (same numbers, same arithmetic; only
// where the coordinates live differs).
TEST(MmltChains, InterleavedCoordinatesRunTheSameChains) {
  const std::string path = test::SourceDir() + "/scenes/glass-torus/glass-torus.gltf";
  CheckReplay(path, 6, true);
  ChainRun together = RunChains(path, 6, 24, 200, 0.3f, false), interleaved = RunChains(path, 6, 24, 200, 0.3f, true);
  ASSERT_EQ(together.mutated.size(), interleaved.mutated.size());
  ASSERT_GT(together.mutated.size(), size_t(24));
  size_t same = 0;
  for (size_t c = 0; c < together.mutated.size(); ++c) {
    const MmltChain &a = together.mutated[c], &b = interleaved.mutated[c];
    same += a.pixel == b.pixel && a.current.x == b.current.x && a.current.y == b.current.y &&
            a.current.z == b.current.z && a.current.w == b.current.w && a.iteration == b.iteration &&
            a.small_accepted == b.small_accepted && a.large_accepted == b.large_accepted;
  }
  EXPECT_EQ(same, together.mutated.size());
}
