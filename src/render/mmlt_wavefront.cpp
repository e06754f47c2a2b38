// Wavefront MMLT: the host's side of kernels/wavefront/mmlt.cl (its opening comment has
// the stages). A launch's mutations are one loop of passes over the queues, each pass
//   step (shadow rays, steps, next proposals) -> extend -> shade camera, shade light,
// until no chain has a path in flight and none has a mutation left. The queue lengths
// stay on the device, so the host enqueues passes without waiting for them.
#include "render/mmlt_wavefront.h"

// The record sizes the kernels use (plain #defines, shared with kernels/wavefront/).
#include "../../kernels/wavefront/layout.h"

#include <initializer_list>
#include <stdexcept>
#include <tuple>

namespace selmlt {

MmltWavefront::MmltWavefront(RenderSession& s, KernelDesign design, const MmltChainBuffers& b, size_t num_chains,
                             int max_length)
    : chains_(num_chains), max_length_(max_length), launches_(s, MethodName(s.settings.method)) {
  const size_t f4 = 4 * sizeof(float);
  // One path in flight per chain: the queues hold at most every chain once (the next-path
  // queues twice over: camera paths in the first half, light paths in the second).
  state_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, chains_ * SL_WF_MMLT_SLOTS * f4, "wavefront MMLT path states");
  shadows_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, chains_ * SL_WF_SHADOW_SLOTS * f4, "wavefront MMLT shadow rays");
  for (cl::Buffer& q : next_)
    q = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, 2 * chains_ * sizeof(cl_uint), "wavefront MMLT path queue");
  for (cl::Buffer& q : shadow_queue_)
    q = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, chains_ * sizeof(cl_uint), "wavefront MMLT shadow queue");
  done_queue_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, chains_ * sizeof(cl_uint), "wavefront MMLT step queue");
  counts_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, SL_WF_MMLT_COUNTERS * sizeof(cl_uint),
                           "wavefront MMLT queue counters");

  std::string opts = "-DSL_SOURCE_PSS -DSL_WF_IBPT -DSL_WF_MMLT";
  if (design == KernelDesign::kWavefrontSoa) opts += " -DSL_WF_SOA";
  program_ = s.Program("wavefront/mmlt.cl", opts);
  const cl_float large_step = cl_float(s.settings.large_step), sigma = cl_float(s.settings.small_step);
  const cl_uint cap = cl_uint(chains_);
  // The arguments every pushing kernel ends with (next, shadow_queue, done_queue, counts,
  // cur, capacity); next, shadow_queue and cur are set per launch.
  auto queues = [&](cl::Kernel& k, int a) {
    k.setArg(a + 2, done_queue_);
    k.setArg(a + 3, counts_);
    k.setArg(a + 5, cap);
  };
  auto buffers = [](cl::Kernel& k, int a, std::initializer_list<const cl::Buffer*> list) {
    for (const cl::Buffer* buf : list) k.setArg(a++, *buf);
    return a;
  };

  begin_ = cl::Kernel(program_, "wf_mmlt_begin");
  int a = buffers(begin_, s.dscene.SetArgs(begin_), {&b.chains, &b.coords, &state_, &shadows_, &b.length_duty});
  begin_.setArg(a++, cap);
  begin_arg_ = a;  // mutations
  begin_.setArg(a + 1, large_step);
  begin_.setArg(a + 2, sigma);
  begin_.setArg(a + 3, next_[0]);
  begin_.setArg(a + 4, shadow_queue_[0]);
  begin_.setArg(a + 7, cl_uint(0));
  queues(begin_, a + 3);

  step_ = cl::Kernel(program_, "wf_mmlt_step");
  a = buffers(step_, s.dscene.SetArgs(step_),
              {&b.chains, &b.coords, &state_, &shadows_, &b.importance, &b.length_scale, &b.length_mis,
               &b.splat_direct, &b.splat_indirect, &b.odd_splat_direct, &b.odd_splat_indirect});
  step_arg_ = a;  // shadow_in; next, shadow_queue at + 3, cur at + 7
  step_.setArg(a + 1, large_step);
  step_.setArg(a + 2, sigma);
  queues(step_, a + 3);

  extend_ = cl::Kernel(program_, "wf_mmlt_extend");
  a = s.dscene.SetArgs(extend_);
  extend_.setArg(a++, state_);
  extend_arg_ = a;  // queue; cur at + 2
  extend_.setArg(a + 1, counts_);
  extend_.setArg(a + 3, cap);

  for (auto [k, name, arg] : {std::tuple{&shade_camera_, "wf_mmlt_shade_camera", &camera_arg_},
                              std::tuple{&shade_light_, "wf_mmlt_shade_light", &light_arg_}}) {
    *k = cl::Kernel(program_, name);
    a = buffers(*k, s.dscene.SetArgs(*k), {&b.chains, &b.coords, &state_, &shadows_});
    *arg = a;  // queue; next, shadow_queue at + 3, cur at + 7
    k->setArg(a + 1, large_step);
    k->setArg(a + 2, sigma);
    queues(*k, a + 3);
  }
}

void MmltWavefront::Mutate(long count) {
  if (count <= 0 || chains_ == 0) return;
  cl_uint n[SL_WF_MMLT_COUNTERS] = {};
  begin_.setArg(begin_arg_, cl_uint(count));
  launches_.LaunchCounting(begin_, chains_, "mmlt begin", counts_, n, SL_WF_MMLT_COUNTERS);
  // A proposal's path takes at most max_length extends, and a chain makes `count`
  // proposals one after another: more passes than that is a bug, not a slow scene.
  const long max_passes = count * long(max_length_ + 3) + 8;
  long passes = 0;
  // One blocking read of the counters per pass, after it: the kernels read their queue
  // lengths on the device, so the host only needs bounds to size the launches. The step
  // kernel's queues are known exactly; each chain it steps queues at most one new path,
  // which bounds the extend and shade queues. (Skipping that read, with launches over
  // every chain that has mutations left, measured slower: most passes of a launch have
  // few paths left, the long chains' tail.)
  for (cl_uint cur = 0;; cur ^= 1) {
    const size_t camera = n[SL_WF_COUNT_NEXT(cur)], light = n[SL_WF_COUNT_NEXT(cur) + 1];
    const size_t stepped = size_t(n[SL_WF_COUNT_SHADOW(cur)]) + n[SL_WF_COUNT_DONE];
    if (camera + light + stepped == 0) break;
    if (++passes > max_passes)
      throw std::logic_error("wavefront MMLT: the queues did not drain in " + std::to_string(max_passes) + " passes");
    // next_[cur] and shadow_queue_[cur] hold what the last pass (or begin) queued; the
    // step queues its next proposals in next_[cur] too, the shade kernels in the others.
    if (stepped > 0) {
      step_.setArg(step_arg_, shadow_queue_[cur]);
      step_.setArg(step_arg_ + 3, next_[cur]);
      step_.setArg(step_arg_ + 4, shadow_queue_[cur ^ 1]);
      step_.setArg(step_arg_ + 7, cur);
      launches_.Enqueue(step_, stepped, "mmlt step");
    }
    // Launched in every pass: it also resets the counters of the queues this pass fills.
    extend_.setArg(extend_arg_, next_[cur]);
    extend_.setArg(extend_arg_ + 2, cur);
    launches_.Enqueue(extend_, camera + light + stepped, "mmlt extend");
    for (auto [k, arg, bound, what] : {std::tuple{&shade_camera_, camera_arg_, camera + stepped, "mmlt shade camera"},
                                       std::tuple{&shade_light_, light_arg_, light + stepped, "mmlt shade light"}}) {
      if (bound == 0) continue;
      k->setArg(arg, next_[cur]);
      k->setArg(arg + 3, next_[cur ^ 1]);
      k->setArg(arg + 4, shadow_queue_[cur ^ 1]);
      k->setArg(arg + 7, cur);
      launches_.Enqueue(*k, bound, what);
    }
    launches_.ReadCounters(counts_, n, SL_WF_MMLT_COUNTERS, "mmlt passes");
  }
}

}  // namespace selmlt
