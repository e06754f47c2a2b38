// The path code draws every random number through the sample source: fed a plain array
// holding a render source's numbers (the counter-based hash, or the Sobol points),
// computed on the host, it builds exactly the same path. This is what lets an MMLT
// chain's primary-sample-space vector drive the same code.
#include <gtest/gtest.h>

#include <selmlt/scene.h>
#include <selmlt/sobol.h>

#include <vector>

#include "../../kernels/sampling/dims.h"
#include "accel/bvh.h"
#include "cl/program.h"
#include "render/device_scene.h"
#include "test_support.h"

using namespace selmlt;

namespace {
struct Traced {
  std::vector<sl_float4> vertices;
  sl_float4 direct, indirect;
};

Traced TraceOne(DeviceContext& dc, cl::Program& prog, const DeviceScene& ds, const std::vector<float>& u, int stride,
                uint32_t seed, uint32_t sample, int px, int py) {
  const int max_record = 80;
  cl::Kernel k(prog, "pt_trace_one");
  int a = ds.SetArgs(k);
  cl::Buffer ub(dc.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, std::max<size_t>(16, u.size() * 4),
                u.empty() ? std::vector<float>(4).data() : const_cast<float*>(u.data()));
  cl::Buffer rec(dc.context, CL_MEM_READ_WRITE, (max_record + 1) * sizeof(sl_float4));
  cl::Buffer out(dc.context, CL_MEM_READ_WRITE, 2 * sizeof(sl_float4));
  k.setArg(a++, ub);
  k.setArg(a++, stride);
  k.setArg(a++, seed);
  k.setArg(a++, sample);
  k.setArg(a++, px);
  k.setArg(a++, py);
  k.setArg(a++, rec);
  k.setArg(a++, max_record);
  k.setArg(a++, out);
  dc.queue.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(1));
  std::vector<sl_float4> r(max_record + 1), o(2);
  dc.queue.enqueueReadBuffer(rec, CL_TRUE, 0, r.size() * sizeof(sl_float4), r.data());
  dc.queue.enqueueReadBuffer(out, CL_TRUE, 0, o.size() * sizeof(sl_float4), o.data());
  Traced t;
  t.vertices.assign(r.begin(), r.begin() + int(r[max_record].x));
  t.direct = o[0];
  t.indirect = o[1];
  return t;
}
}  // namespace

namespace {
// The number a source gives decision (stream, dim) of sample `sample` of path `path`,
// computed on the host from the shared headers.
using HostNumbers = float (*)(uint32_t seed, uint32_t path, uint32_t sample, int stream, int dim);

float HashNumber(uint32_t seed, uint32_t path, uint32_t sample, int stream, int dim) {
  return sl_hash_uniform(sl_path_key(seed, path, sample), stream, dim);
}

float SobolNumber(uint32_t seed, uint32_t path, uint32_t sample, int stream, int dim) {
  const int first = sl_decision_dim(stream, dim);
  if (sl_decision_vertex(stream, first) >= SL_SOBOL_VERTICES) return sl_hash_uniform(sl_path_key(seed, path, sample), stream, dim);
  return sl_sobol_uniform(sl_path_key(seed, path, 0xffffffffu), sample, stream, first, dim - first);
}

struct Source {
  const char* define;
  HostNumbers numbers;
};

}  // namespace

class SampleSourceReplay : public ::testing::TestWithParam<Source> {};

TEST_P(SampleSourceReplay, ArrayOfTheSourcesNumbersRebuildsTheSamePath) {
  LoadOptions lo;
  lo.width = 64;
  lo.height = 64;
  // The glass and mirror spheres exercise delta lobes, refraction and lobe choice.
  Scene scene = LoadScene(test::SharedDir() + "/scenes/conv-CornellBox-Sphere/CornellBox-Sphere.gltf", lo);
  scene.globals.max_depth = 64;
  scene.globals.rr_depth = 2;
  Bvh bvh = BuildBvh(scene.triangles);
  ApplyBvhOrder(scene, bvh);
  DeviceContext dc(ChooseDevice(""));
  DeviceScene ds = UploadScene(dc, scene, bvh);
  // The renderer's options (session.cpp): the hash program is that of a path-traced render of the scene, compiled once.
  std::string opts = FeatureDefines(scene.features) + " -cl-mad-enable -cl-unsafe-math-optimizations";
  cl::Program hash = BuildProgram(dc, "pt.cl", opts + " " + GetParam().define);
  cl::Program array = BuildProgram(dc, "pt.cl", opts + " -DSL_SOURCE_ARRAY");
  const int stride = 2 + 4 * 70;
  const uint32_t seed = 7;
  int long_paths = 0, nonzero = 0;
  for (int i = 0; i < 40; ++i) {
    int px = (i * 37) % 64, py = (i * 23 + 5) % 64;
    uint32_t sample = uint32_t(i * 3);
    Traced a = TraceOne(dc, hash, ds, {}, 0, seed, sample, px, py);
    // The same numbers, computed on the host by the shared header's generator.
    std::vector<float> u(SL_NUM_STREAMS * stride);
    for (int s = 0; s < SL_NUM_STREAMS; ++s)
      for (int d = 0; d < stride; ++d) u[s * stride + d] = GetParam().numbers(seed, sl_uint(py * 64 + px), sample, s, d);
    Traced b = TraceOne(dc, array, ds, u, stride, seed, sample, px, py);
    ASSERT_EQ(a.vertices.size(), b.vertices.size()) << "pixel " << px << "," << py;
    for (size_t v = 0; v < a.vertices.size(); ++v) {
      EXPECT_EQ(a.vertices[v].w, b.vertices[v].w) << "triangle of vertex " << v;
      EXPECT_FLOAT_EQ(a.vertices[v].x, b.vertices[v].x);
      EXPECT_FLOAT_EQ(a.vertices[v].y, b.vertices[v].y);
      EXPECT_FLOAT_EQ(a.vertices[v].z, b.vertices[v].z);
    }
    EXPECT_FLOAT_EQ(a.direct.x + a.indirect.x, b.direct.x + b.indirect.x);
    EXPECT_FLOAT_EQ(a.direct.y, b.direct.y);
    EXPECT_FLOAT_EQ(a.indirect.z, b.indirect.z);
    long_paths += a.vertices.size() >= 3;
    nonzero += (a.direct.x + a.indirect.x) > 0;
  }
  // The comparison means something only if paths are long and carry light.
  EXPECT_GT(long_paths, 10);
  EXPECT_GT(nonzero, 10);
  // A different array gives a different path: the array is really what is read.
  std::vector<float> other(SL_NUM_STREAMS * stride, 0.3f);
  Traced c = TraceOne(dc, array, ds, other, stride, seed, 0, 32, 32);
  Traced d = TraceOne(dc, hash, ds, {}, 0, seed, 0, 32, 32);
  EXPECT_TRUE(c.vertices.size() != d.vertices.size() || c.vertices[0].x != d.vertices[0].x ||
              (c.vertices.size() > 1 && c.vertices[1].x != d.vertices[1].x));
}

INSTANTIATE_TEST_SUITE_P(Sources, SampleSourceReplay,
                         ::testing::Values(Source{"-DSL_SOURCE_HASH", HashNumber}, Source{"-DSL_SOURCE_SOBOL", SobolNumber}),
                         [](const ::testing::TestParamInfo<Source>& i) {
                           return std::string(i.param.numbers == HashNumber ? "Hash" : "Sobol");
                         });
