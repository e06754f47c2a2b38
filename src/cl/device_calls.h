// The device calls a render makes, each failing with one line that says what was being
// done: allocating a buffer, and running a kernel in launches short enough for a GPU
// display watchdog. Every allocation and launch of a render goes through here, which is
// also where the tests inject faults (SELMLT_FAULT, below).
#pragma once

#include "cl/device.h"

#include <string>

namespace selmlt {

// A device buffer of `bytes` (`host` copied in when given, with CL_MEM_COPY_HOST_PTR).
// Refuses a size over the device's largest allocation before asking the driver, since
// some drivers accept it and fail later, at a launch. Throws DeviceError naming `what`.
cl::Buffer AllocateBuffer(DeviceContext& dc, cl_mem_flags flags, size_t bytes, const std::string& what,
                          const void* host = nullptr);

// Bytes of every device buffer AllocateBuffer has made in this process (never lowered
// when one is released): what the tests of "skip what is not needed" count.
size_t AllocatedBytes();

// Runs `kernel` over work items [0, items) (rounded up to whole work-groups of `local`)
// and waits for it. Throws DeviceError naming `what` when the launch or the wait fails.
void RunKernel(DeviceContext& dc, const cl::Kernel& kernel, size_t items, size_t local, const std::string& what);
// The same without the wait: the launch joins the device's in-order queue (a later
// blocking read or finish waits for it, and reports its failure).
void EnqueueKernel(DeviceContext& dc, const cl::Kernel& kernel, size_t items, size_t local, const std::string& what);

// A kernel run over many work items in several launches of about `target_seconds` each,
// so that no launch keeps a GPU busy long enough for a display watchdog (about 2 s on
// most desktops) to reset it. The work items of a launch are a contiguous range given by
// the global offset, so kernels index their work by get_global_id(0) as before. The size
// of a launch adapts to the time the last one took.
class BoundedLaunches {
 public:
  BoundedLaunches(size_t items, size_t local, double target_seconds);
  // One run over all the work items; adds its launches to *launches and raises
  // *longest_seconds to its longest launch.
  void Run(DeviceContext& dc, const cl::Kernel& kernel, const std::string& what, long* launches,
           double* longest_seconds);
  size_t chunk() const { return chunk_; }  // work items in the next launch

  // The next launch's size after one of `chunk` items took `seconds`: the target's share,
  // at most twice or half the last one (timings of short launches are noisy), in whole
  // work-groups, from one work-group to all items.
  static size_t NextChunk(size_t chunk, double seconds, double target_seconds, size_t local, size_t items);

 private:
  size_t items_, local_, chunk_;
  double target_;
};

// Fault injection for the tests of the failure paths: SELMLT_FAULT=alloc:N makes the N-th
// AllocateBuffer of the process fail as the driver would (CL_MEM_OBJECT_ALLOCATION_FAILURE),
// SELMLT_FAULT=launch:N the N-th kernel launch (CL_OUT_OF_RESOURCES, as a kernel that
// faulted reports it). Unset, it costs one branch per call.
struct FaultInjection {
  enum Site { kAlloc, kLaunch };
  // Throws cl::Error when `site`'s call of this number is the one SELMLT_FAULT names.
  static void At(Site site, const char* call);
};

}  // namespace selmlt
