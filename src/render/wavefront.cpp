// Wavefront path tracing, light tracing and IBPT: the host's side of kernels/wavefront/pt.cl
// and lt.cl. A pass of `count` samples per pixel is cut into waves of at most WavePaths()
// paths (all pixels of a small image times several samples, or a range of pixels times one
// sample); each wave runs generate, then shadow -> extend -> shade until no path is left.
#include "render/wavefront.h"

// The record sizes the kernels use (plain #defines, shared with kernels/wavefront/).
#include "../../kernels/wavefront/layout.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <stdexcept>
#include <vector>

namespace selmlt {

KernelDesign KernelDesignFromEnvironment() {
  const char* v = std::getenv("SELMLT_KERNELS");
  if (!v || !*v) return KernelDesign::kMegakernel;
  const std::string s = v;
  if (s == "megakernel") return KernelDesign::kMegakernel;
  if (s == "wavefront" || s == "wavefront-aos") return KernelDesign::kWavefrontAos;
  if (s == "wavefront-soa") return KernelDesign::kWavefrontSoa;
  throw std::invalid_argument("SELMLT_KERNELS=" + s + ": megakernel, wavefront, wavefront-aos or wavefront-soa");
}

void StageLaunches::Launch(cl::Kernel& k, size_t items, const std::string& what) {
  auto t0 = std::chrono::steady_clock::now();
  RunKernel(s_.dc, k, items, s_.work_group_size, what);
  const double dt = Seconds(t0);
  ++s_.stats.launches;
  s_.stats.longest_launch_seconds = std::max(s_.stats.longest_launch_seconds, dt);
  if (debug_) {
    Stage& st = stages_[what];
    st.seconds += dt;
    st.items += double(items);
    ++st.launches;
  }
}

void StageLaunches::Enqueue(cl::Kernel& k, size_t items, const std::string& what) {
  if (debug_) return Launch(k, items, what);
  EnqueueKernel(s_.dc, k, items, s_.work_group_size, what);
  ++s_.stats.launches;
}

void StageLaunches::ReadCounters(const cl::Buffer& counts, cl_uint* counters, int n, const std::string& what) {
  try {
    s_.dc.queue.enqueueReadBuffer(counts, CL_TRUE, 0, n * sizeof(cl_uint), counters);
  } catch (const cl::Error& e) {
    throw ClFailure("reading the queue counters of " + what, e);
  }
}

void StageLaunches::LaunchCounting(cl::Kernel& k, size_t items, const std::string& what, const cl::Buffer& counts,
                                   cl_uint* counters, int n) {
  try {
    // Not blocking: Launch waits for the kernel, and so for this write before it, while
    // `counters` is still ours.
    s_.dc.queue.enqueueWriteBuffer(counts, CL_FALSE, 0, n * sizeof(cl_uint), counters);
  } catch (const cl::Error& e) {
    throw ClFailure("setting the queue counters of " + what, e);
  }
  Launch(k, items, what);
  ReadCounters(counts, counters, n, what);
}

StageLaunches::~StageLaunches() {
  for (const auto& [name, st] : stages_)
    std::fprintf(stderr, "wavefront %s: %s: %.3f s, %ld launches, %.3g work items\n", label_.c_str(), name.c_str(),
                 st.seconds, st.launches, st.items);
}

namespace {

// Paths in flight at once: 2^18 (a 512x512 image, one sample each) keeps every stage's
// launch wide enough for a GPU (thousands of work items even after most paths ended),
// at 192 bytes of state and pending shadow ray per path (48 MB; ibpt: 336 bytes, 84 MB,
// its paths carrying their MIS state). SELMLT_WAVEFRONT_PATHS
// overrides it (bench/wavefront.sh: smaller waves fit a CPU's caches).
size_t WavePaths() {
  const char* v = std::getenv("SELMLT_WAVEFRONT_PATHS");
  if (!v) return size_t(1) << 18;
  char* end = nullptr;
  const long n = std::strtol(v, &end, 10);
  if (end == v || *end != '\0' || n < 64 || n > (1L << 24))
    throw std::invalid_argument(std::string("SELMLT_WAVEFRONT_PATHS=") + v + ": a path count from 64 to 16777216");
  return size_t(n);
}

// One driver for the three methods: pt runs a camera wave (kernels/wavefront/pt.cl), lt
// a light wave (lt.cl), ibpt both programs built with SL_WF_IBPT, a camera wave and then
// a light wave over the same pixel samples, as render_pixel_samples traces a pixel
// sample's camera and light sub-paths (the two waves share the buffers: one wave's paths
// are all done before the next starts). Both programs take the same arguments: a wave is
// generate, then while paths are left shadow (the queries of the stage before), extend
// and shade, then (camera waves) finish.
class Wavefront {
 public:
  Wavefront(RenderSession& s, OmcMethod method, KernelDesign design) : s_(s), launches_(s, OmcMethodName(method)) {
    pixels_ = size_t(s.film->width) * s.film->height;
    const size_t cap = WavePaths();
    chunk_ = std::min(pixels_, cap);
    samples_per_wave_ = std::max<size_t>(1, cap / chunk_);
    capacity_ = chunk_ * samples_per_wave_;
    const bool ibpt = method == OmcMethod::kIbpt;
    std::string opts = SamplerDefine(s.settings.sampler);
    if (design == KernelDesign::kWavefrontSoa) opts += " -DSL_WF_SOA";
    if (ibpt) opts += " -DSL_WF_IBPT";
    const size_t f4 = 4 * sizeof(float), slots = ibpt ? SL_WF_IBPT_SLOTS : SL_WF_SLOTS;
    state_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, capacity_ * slots * f4, "wavefront path states");
    shadows_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, capacity_ * SL_WF_SHADOW_SLOTS * f4, "wavefront shadow rays");
    for (cl::Buffer& q : queue_)
      q = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, capacity_ * sizeof(cl_uint), "wavefront path queue");
    shadow_queue_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, capacity_ * sizeof(cl_uint), "wavefront shadow queue");
    counts_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, 2 * sizeof(cl_uint), "wavefront queue counters");
    switch (method) {
      case OmcMethod::kPt: waves_.push_back(MakeStages(true, "wavefront", opts)); break;
      case OmcMethod::kLt: waves_.push_back(MakeStages(false, "wavefront", opts)); break;
      case OmcMethod::kIbpt:
        waves_.push_back(MakeStages(true, "wavefront camera", opts));
        waves_.push_back(MakeStages(false, "wavefront light", opts));
        break;
      case OmcMethod::kAuto: throw std::invalid_argument("the wavefront kernels render pt, lt or ibpt, not auto");
    }
  }

  // Samples first .. first + count - 1 of every pixel (or light-path index), from this
  // member's sample indices.
  void Run(long first, long count) {
    if (uint64_t(first) + uint64_t(count) > s_.streams.size)
      throw std::invalid_argument("more samples per pixel than one device's share of the sample indices (" +
                                  std::to_string(s_.streams.size) + ")");
    for (long done = 0; done < count;) {
      const size_t samples = std::min<size_t>(samples_per_wave_, size_t(count - done));
      for (size_t p0 = 0; p0 < pixels_; p0 += chunk_)
        for (Stages& w : waves_)
          Wave(w, cl_uint(p0), cl_uint(std::min(chunk_, pixels_ - p0)),
               cl_uint(s_.streams.base + uint64_t(first + done)), cl_uint(samples));
      done += long(samples);
    }
  }

 private:
  // The kernels of one program (kernels/wavefront/pt.cl for camera paths, lt.cl for light
  // paths) bound to the shared buffers; `label` names its launches.
  struct Stages {
    cl::Program program;
    cl::Kernel generate, extend, shade, shadow, finish;
    int gen_arg = 0, ext_arg = 0, shade_arg = 0, shadow_arg = 0;
    bool camera = false;
    std::string generate_name, extend_name, shade_name, shadow_name, finish_name;
  };

  Stages MakeStages(bool camera, const std::string& label, const std::string& opts) {
    RenderSession& s = s_;
    Stages w;
    w.camera = camera;
    const std::string kind = camera ? "pt" : "lt";
    w.generate_name = label + " generate";
    w.extend_name = label + " extend";
    w.shade_name = label + " shade";
    w.shadow_name = label + " shadow rays";
    w.finish_name = label + " finish";
    w.program = s.Program("wavefront/" + kind + ".cl", opts);
    const cl::Buffer& film_direct = w.camera ? s.film->direct : s.film->splat_direct;
    const cl::Buffer& film_indirect = w.camera ? s.film->indirect : s.film->splat_indirect;

    const cl_uint seed = cl_uint(s.settings.seed), cap32 = cl_uint(capacity_);
    const std::string prefix = "wf_" + kind + "_";
    w.generate = cl::Kernel(w.program, (prefix + "generate").c_str());
    int a = s.dscene.SetArgs(w.generate);
    for (const cl::Buffer* b : {&state_, &shadows_, &queue_[0], &shadow_queue_, &counts_}) w.generate.setArg(a++, *b);
    w.generate.setArg(a++, seed);
    w.gen_arg = a;  // first_pixel, chunk, first_sample, n
    w.generate.setArg(a + 4, cap32);

    w.extend = cl::Kernel(w.program, (prefix + "extend").c_str());
    a = s.dscene.SetArgs(w.extend);
    w.extend.setArg(a++, state_);
    w.ext_arg = a;  // queue, n
    w.extend.setArg(a + 2, cap32);

    w.shade = cl::Kernel(w.program, (prefix + "shade").c_str());
    a = s.dscene.SetArgs(w.shade);
    w.shade.setArg(a++, state_);
    w.shade.setArg(a++, shadows_);
    w.shade_arg = a;  // queue, n, next
    w.shade.setArg(a + 3, shadow_queue_);
    w.shade.setArg(a + 4, counts_);
    w.shade.setArg(a + 5, seed);
    w.shade.setArg(a + 6, cap32);

    w.shadow = cl::Kernel(w.program, (prefix + "shadow").c_str());
    a = s.dscene.SetArgs(w.shadow);
    w.shadow.setArg(a++, state_);
    w.shadow.setArg(a++, shadows_);
    w.shadow.setArg(a++, shadow_queue_);
    w.shadow_arg = a;  // n
    w.shadow.setArg(a + 1, cap32);
    w.shadow.setArg(a + 2, film_direct);
    w.shadow.setArg(a + 3, film_indirect);

    if (w.camera) {
      w.finish = cl::Kernel(w.program, "wf_pt_finish");
      w.finish.setArg(0, state_);
      w.finish.setArg(1, film_direct);
      w.finish.setArg(2, film_indirect);
      w.finish.setArg(6, cap32);
    }
    return w;
  }

  void Wave(Stages& w, cl_uint first_pixel, cl_uint chunk, cl_uint first_sample, cl_uint samples) {
    const cl_uint n0 = chunk * samples;
    w.generate.setArg(w.gen_arg, first_pixel);
    w.generate.setArg(w.gen_arg + 1, chunk);
    w.generate.setArg(w.gen_arg + 2, first_sample);
    w.generate.setArg(w.gen_arg + 3, n0);
    cl_uint counts[2];
    counts[0] = counts[1] = 0;
    launches_.LaunchCounting(w.generate, n0, w.generate_name, counts_, counts, 2);
    for (int cur = 0;; cur ^= 1) {
      if (counts[1] > 0) {
        w.shadow.setArg(w.shadow_arg, counts[1]);
        launches_.Launch(w.shadow, counts[1], w.shadow_name);
      }
      const cl_uint n = counts[0];
      if (n == 0) break;
      w.extend.setArg(w.ext_arg, queue_[cur]);
      w.extend.setArg(w.ext_arg + 1, n);
      launches_.Launch(w.extend, n, w.extend_name);
      w.shade.setArg(w.shade_arg, queue_[cur]);
      w.shade.setArg(w.shade_arg + 1, n);
      w.shade.setArg(w.shade_arg + 2, queue_[cur ^ 1]);
      counts[0] = counts[1] = 0;
      launches_.LaunchCounting(w.shade, n, w.shade_name, counts_, counts, 2);
    }
    if (w.camera) {
      w.finish.setArg(3, first_pixel);
      w.finish.setArg(4, chunk);
      w.finish.setArg(5, samples);
      launches_.Launch(w.finish, chunk, w.finish_name);
    }
  }

 private:
  RenderSession& s_;
  StageLaunches launches_;
  size_t pixels_ = 0, chunk_ = 0, samples_per_wave_ = 1, capacity_ = 0;
  cl::Buffer state_, shadows_, queue_[2], shadow_queue_, counts_;
  std::vector<Stages> waves_;  // run in this order over each wave's pixel samples
};

}  // namespace

void RunWavefront(RenderSession& s, OmcMethod method, KernelDesign design) {
  Wavefront wf(s, method, design);
  PassLoop loop(s, OmcMethodName(method));
  loop.Run([&](long first, long count) { wf.Run(first, count); });
}

}  // namespace selmlt
