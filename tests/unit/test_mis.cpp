// IBPT's MIS weights: the running ratios each sub-path carries (kernels/integrators/mis.h)
// give, for every contribution, exactly the power-heuristic weight p_s^2 / sum p^2 of its
// strategy recomputed from the whole recorded path (kernels/tests/mis_probe.cl). The
// recomputed weights of the three strategies sum to 1, so the integrator's do too: this
// is what makes IBPT unbiased, strategy by strategy and length by length.
#include <gtest/gtest.h>

#include <selmlt/scene.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <vector>

#include "accel/bvh.h"
#include "cl/program.h"
#include "render/device_scene.h"
#include "test_support.h"

using namespace selmlt;

namespace {

// Must match kernels/integrators/mis.h under SL_MIS_PROBE.
constexpr int kProbeVerts = 10, kProbeEvents = 24, kEventSize = 1 + kProbeVerts;

struct Checked {
  std::map<std::pair<int, int>, int> count;  // (strategy, k) -> events checked
  int events = 0, mismatches = 0, unnormalised = 0;
  double sum_err = 0, worst = 0;
};

Checked CheckScene(const std::string& path, int max_depth, uint32_t seed) {
  LoadOptions lo;
  lo.width = 64;
  lo.height = 64;
  Scene scene = LoadScene(path, lo);
  scene.globals.max_depth = max_depth;
  scene.globals.rr_depth = 64;  // no roulette: long paths stay common
  Bvh bvh = BuildBvh(scene.triangles);
  ApplyBvhOrder(scene, bvh);
  DeviceContext dc(ChooseDevice(""));
  DeviceScene ds = UploadScene(dc, scene, bvh);
  cl::Program prog =
      BuildProgram(dc, "tests/mis_probe.cl", FeatureDefines(scene.features) + " -DSL_SOURCE_HASH -DSL_MIS_PROBE");
  const size_t n = 64 * 64;
  auto buf = [&](size_t bytes) { return cl::Buffer(dc.context, CL_MEM_READ_WRITE, bytes); };
  cl::Buffer fd = buf(n * 16), fi = buf(n * 16), sd = buf(n * 16), si = buf(n * 16);
  cl::Buffer events = buf(n * kProbeEvents * kEventSize * 16), counts = buf(n * 4);
  sl_float4 zero{0, 0, 0, 0};
  dc.queue.enqueueFillBuffer(sd, zero, 0, n * 16);
  dc.queue.enqueueFillBuffer(si, zero, 0, n * 16);
  cl::Kernel trace(prog, "mis_probe_trace");
  int a = ds.SetArgs(trace);
  for (cl::Buffer* b : {&fd, &fi, &sd, &si, &events, &counts}) trace.setArg(a++, *b);
  trace.setArg(a++, cl_uint(seed));
  dc.queue.enqueueNDRangeKernel(trace, cl::NullRange, cl::NDRange(n));
  std::vector<sl_float4> ev(n * kProbeEvents * kEventSize);
  std::vector<int> cnt(n);
  dc.queue.enqueueReadBuffer(events, CL_TRUE, 0, ev.size() * 16, ev.data());
  dc.queue.enqueueReadBuffer(counts, CL_TRUE, 0, n * 4, cnt.data());
  // Compact the recorded events into one list for the reference kernel.
  std::vector<sl_float4> list;
  for (size_t i = 0; i < n; ++i)
    for (int e = 0; e < cnt[i]; ++e)
      list.insert(list.end(), ev.begin() + (i * kProbeEvents + e) * kEventSize,
                  ev.begin() + (i * kProbeEvents + e + 1) * kEventSize);
  const int num = int(list.size() / kEventSize);
  Checked c;
  if (num == 0) return c;  // nothing to check: the caller fails the scene
  cl::Buffer lb(dc.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, list.size() * 16, list.data());
  cl::Buffer out = buf(size_t(num) * 2 * 16);
  cl::Kernel ref(prog, "mis_probe_reference");
  a = ds.SetArgs(ref);
  ref.setArg(a++, lb);
  ref.setArg(a++, num);
  ref.setArg(a++, out);
  // Small work-groups: each work item keeps a whole path of SurfaceHits in private
  // memory, and PoCL puts a work-group's private arrays on one thread's stack.
  dc.queue.enqueueNDRangeKernel(ref, cl::NullRange, cl::NDRange(size_t(num)), cl::NDRange(1));
  std::vector<sl_float4> w(size_t(num) * 2);
  dc.queue.enqueueReadBuffer(out, CL_TRUE, 0, w.size() * 16, w.data());
  for (int e = 0; e < num; ++e) {
    int strategy = int(list[e * kEventSize].x), k = int(list[e * kEventSize].y);
    float expected[3] = {w[2 * e].x, w[2 * e].y, w[2 * e].z};
    float got = w[2 * e].w, min_cos = w[2 * e + 1].x;
    double err = std::fabs(double(got) - expected[strategy]);
    // The three recomputed weights sum to 1 (the header's claim): measured within 1.4e-7
    // over all three scenes (float), bound 1e-5.
    const double sum = double(expected[0]) + expected[1] + expected[2];
    if (!(std::fabs(sum - 1) < 1e-5)) {
      if (c.unnormalised < 10)
        ADD_FAILURE() << path << ": strategy " << strategy << " k " << k << ": the weights sum to " << sum;
      ++c.unnormalised;
    }
    ++c.events;
    ++c.count[{strategy, k}];
    // Both sides and the reference evaluate every factor between the same vertex
    // positions (mis.h), so only float rounding separates them (worst seen: ~2e-6). A
    // factor off by 1 % in a running ratio moves weights by up to 5e-3 (checked by
    // breaking one on purpose).
    c.sum_err += err;
    c.worst = std::max(c.worst, err);
    if (!(err < 1e-4)) {
      if (c.mismatches < 10)
        ADD_FAILURE() << path << ": strategy " << strategy << " k " << k << " weight " << got << " expected "
                      << expected[strategy] << " (all three: " << expected[0] << " " << expected[1] << " "
                      << expected[2] << "), smallest |cos| on the path " << min_cos;
      ++c.mismatches;
    }
  }
  return c;
}

}  // namespace

TEST(IbptMis, RunningRatiosGiveTheWholePathWeightsAtEveryLength) {
  const int max_depth = 7;
  std::map<std::pair<int, int>, int> total;
  // Shared CornellBox-Sphere: mirror and glass spheres put delta vertices anywhere on
  // the path; the project's glass torus adds rough and smooth glass on a floor; the
  // bathroom glossy tiles and a mirror.
  for (const std::string& path :
       {test::SharedDir() + "/scenes/conv-CornellBox-Sphere/CornellBox-Sphere.gltf",
        test::SourceDir() + "/scenes/glass-torus/glass-torus.gltf", test::SourceDir() + "/scenes/bathroom/bathroom.gltf"}) {
    Checked c = CheckScene(path, max_depth, 5);
    std::printf("%s: %d events, mean |w - w_ref| %.2e, worst %.2e\n", path.c_str(), c.events,
                c.events ? c.sum_err / c.events : 0.0, c.worst);
    // Every scene must give its share: measured 3,217 (bathroom) to 23,642 events at this
    // seed; a probe that records few or none would pass the weights unchecked.
    EXPECT_GE(c.events, 1000) << path;
    EXPECT_EQ(c.mismatches, 0) << path;
    EXPECT_EQ(c.unnormalised, 0) << path;
    for (auto& [key, n] : c.count) total[key] += n;
  }
  // Every strategy is exercised at every path length the depth allows (the explicit
  // strategy does not exist at length 1).
  for (int k = 1; k <= max_depth + 1; ++k)
    for (int s = 0; s < 3; ++s) {
      if (s == 1 && k == 1) continue;
      EXPECT_GT((total[{s, k}]), 5) << "strategy " << s << " at length " << k;
    }
}
