// Wavefront path and light tracing: the host's side of kernels/wavefront/pt.cl and lt.cl.
// A pass of `count` samples per pixel is cut into waves of at most WavePaths() paths (all
// pixels of a small image times several samples, or a range of pixels times one sample);
// each wave runs generate, then shadow -> extend -> shade until no path is left.
#include "render/wavefront.h"

// The record sizes the kernels use (plain #defines, shared with kernels/wavefront/).
#include "../../kernels/wavefront/layout.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <stdexcept>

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

namespace {

// Paths in flight at once: 2^18 (a 512x512 image, one sample each) keeps every stage's
// launch wide enough for a GPU (thousands of work items even after most paths ended),
// at 192 bytes of state and pending shadow ray per path (48 MB). SELMLT_WAVEFRONT_PATHS
// overrides it (bench/wavefront.sh: smaller waves fit a CPU's caches).
size_t WavePaths() {
  const char* v = std::getenv("SELMLT_WAVEFRONT_PATHS");
  if (!v) return size_t(1) << 18;
  const long n = std::strtol(v, nullptr, 10);
  if (n < 64 || n > (1L << 24))
    throw std::invalid_argument(std::string("SELMLT_WAVEFRONT_PATHS=") + v + ": a path count from 64 to 16777216");
  return size_t(n);
}

constexpr size_t kStateSlots = SL_WF_SLOTS, kShadowSlots = SL_WF_SHADOW_SLOTS;

// One driver for both programs (kernels/wavefront/pt.cl and lt.cl take the same
// arguments): a wave is generate, then while paths are left shadow (the queries of the
// stage before), extend and shade, then (pt) finish.
class Wavefront {
 public:
  Wavefront(RenderSession& s, const std::string& method, KernelDesign design) : s_(s), method_(method) {
    pixels_ = size_t(s.film->width) * s.film->height;
    const size_t cap = WavePaths();
    chunk_ = std::min(pixels_, cap);
    samples_per_wave_ = std::max<size_t>(1, cap / chunk_);
    capacity_ = chunk_ * samples_per_wave_;
    std::string opts = "-DSL_SOURCE_HASH";
    if (design == KernelDesign::kWavefrontSoa) opts += " -DSL_WF_SOA";
    program_ = s.Program("wavefront/" + method + ".cl", opts);
    const size_t f4 = 4 * sizeof(float);
    state_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, capacity_ * kStateSlots * f4, "wavefront path states");
    shadows_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, capacity_ * kShadowSlots * f4, "wavefront shadow rays");
    for (cl::Buffer& q : queue_)
      q = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, capacity_ * sizeof(cl_uint), "wavefront path queue");
    shadow_queue_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, capacity_ * sizeof(cl_uint), "wavefront shadow queue");
    counts_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, 2 * sizeof(cl_uint), "wavefront queue counters");
    const bool pt = method == "pt";
    const cl::Buffer& film_direct = pt ? s.film->direct : s.film->splat_direct;
    const cl::Buffer& film_indirect = pt ? s.film->indirect : s.film->splat_indirect;

    const cl_uint seed = cl_uint(s.settings.seed), cap32 = cl_uint(capacity_);
    const std::string prefix = "wf_" + method + "_";
    generate_ = cl::Kernel(program_, (prefix + "generate").c_str());
    int a = s.dscene.SetArgs(generate_);
    for (const cl::Buffer* b : {&state_, &shadows_, &queue_[0], &shadow_queue_, &counts_}) generate_.setArg(a++, *b);
    generate_.setArg(a++, seed);
    gen_arg_ = a;  // first_pixel, chunk, first_sample, n
    generate_.setArg(a + 4, cap32);

    extend_ = cl::Kernel(program_, (prefix + "extend").c_str());
    a = s.dscene.SetArgs(extend_);
    extend_.setArg(a++, state_);
    ext_arg_ = a;  // queue, n
    extend_.setArg(a + 2, cap32);

    shade_ = cl::Kernel(program_, (prefix + "shade").c_str());
    a = s.dscene.SetArgs(shade_);
    shade_.setArg(a++, state_);
    shade_.setArg(a++, shadows_);
    shade_arg_ = a;  // queue, n, next
    shade_.setArg(a + 3, shadow_queue_);
    shade_.setArg(a + 4, counts_);
    shade_.setArg(a + 5, seed);
    shade_.setArg(a + 6, cap32);

    shadow_ = cl::Kernel(program_, (prefix + "shadow").c_str());
    a = s.dscene.SetArgs(shadow_);
    shadow_.setArg(a++, state_);
    shadow_.setArg(a++, shadows_);
    shadow_.setArg(a++, shadow_queue_);
    shadow_arg_ = a;  // n
    shadow_.setArg(a + 1, cap32);
    shadow_.setArg(a + 2, film_direct);
    shadow_.setArg(a + 3, film_indirect);

    if (pt) {
      finish_ = cl::Kernel(program_, "wf_pt_finish");
      finish_.setArg(0, state_);
      finish_.setArg(1, film_direct);
      finish_.setArg(2, film_indirect);
      finish_.setArg(6, cap32);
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
        Wave(cl_uint(p0), cl_uint(std::min(chunk_, pixels_ - p0)), cl_uint(s_.streams.base + uint64_t(first + done)),
             cl_uint(samples));
      done += long(samples);
    }
  }

 private:
  void Launch(cl::Kernel& k, size_t items, const char* what) {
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

  // Zeroes the queue counters, runs `k` over `items`, and reads the counters back.
  void LaunchCounting(cl::Kernel& k, size_t items, const char* what, cl_uint counts[2]) {
    static const cl_uint kZero[2] = {0, 0};
    s_.dc.queue.enqueueWriteBuffer(counts_, CL_FALSE, 0, sizeof kZero, kZero);
    Launch(k, items, what);
    s_.dc.queue.enqueueReadBuffer(counts_, CL_TRUE, 0, 2 * sizeof(cl_uint), counts);
  }

  void Wave(cl_uint first_pixel, cl_uint chunk, cl_uint first_sample, cl_uint samples) {
    const cl_uint n0 = chunk * samples;
    generate_.setArg(gen_arg_, first_pixel);
    generate_.setArg(gen_arg_ + 1, chunk);
    generate_.setArg(gen_arg_ + 2, first_sample);
    generate_.setArg(gen_arg_ + 3, n0);
    cl_uint counts[2];
    LaunchCounting(generate_, n0, "wavefront generate", counts);
    for (int cur = 0;; cur ^= 1) {
      if (counts[1] > 0) {
        shadow_.setArg(shadow_arg_, counts[1]);
        Launch(shadow_, counts[1], "wavefront shadow rays");
      }
      const cl_uint n = counts[0];
      if (n == 0) break;
      extend_.setArg(ext_arg_, queue_[cur]);
      extend_.setArg(ext_arg_ + 1, n);
      Launch(extend_, n, "wavefront extend");
      shade_.setArg(shade_arg_, queue_[cur]);
      shade_.setArg(shade_arg_ + 1, n);
      shade_.setArg(shade_arg_ + 2, queue_[cur ^ 1]);
      LaunchCounting(shade_, n, "wavefront shade", counts);
    }
    if (method_ == "pt") {
      finish_.setArg(3, first_pixel);
      finish_.setArg(4, chunk);
      finish_.setArg(5, samples);
      Launch(finish_, chunk, "wavefront finish");
    }
  }

  // SELMLT_DEBUG_WAVEFRONT: where the time goes, per stage (printed at the end).
  struct Stage {
    double seconds = 0, items = 0;
    long launches = 0;
  };
  std::map<std::string, Stage> stages_;
  const bool debug_ = std::getenv("SELMLT_DEBUG_WAVEFRONT") != nullptr;

 public:
  ~Wavefront() {
    for (const auto& [name, st] : stages_)
      std::fprintf(stderr, "wavefront %s: %s: %.3f s, %ld launches, %.3g work items\n", method_.c_str(), name.c_str(),
                   st.seconds, st.launches, st.items);
  }

 private:
  RenderSession& s_;
  std::string method_;
  size_t pixels_ = 0, chunk_ = 0, samples_per_wave_ = 1, capacity_ = 0;
  cl::Program program_;
  cl::Buffer state_, shadows_, queue_[2], shadow_queue_, counts_;
  cl::Kernel generate_, extend_, shade_, shadow_, finish_;
  int gen_arg_ = 0, ext_arg_ = 0, shade_arg_ = 0, shadow_arg_ = 0;
};

}  // namespace

void RunWavefront(RenderSession& s, const std::string& method, KernelDesign design) {
  Wavefront wf(s, method, design);
  PassLoop loop(s, method.c_str());
  loop.Run([&](long first, long count) { wf.Run(first, count); });
}

}  // namespace selmlt
