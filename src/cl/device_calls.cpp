#include "cl/device_calls.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>

namespace selmlt {

namespace {

struct FaultPlan {
  int site = -1;  // FaultInjection::Site, or -1: none
  long call = 0;  // 1-based
};

FaultPlan ReadFaultPlan() {
  FaultPlan p;
  const char* v = std::getenv("SELMLT_FAULT");
  if (!v) return p;
  const char* colon = std::strchr(v, ':');
  if (!colon) return p;
  std::string site(v, colon);
  long n = std::atol(colon + 1);
  if (n <= 0) return p;
  if (site == "alloc") p.site = FaultInjection::kAlloc;
  if (site == "launch") p.site = FaultInjection::kLaunch;
  p.call = n;
  return p;
}

std::string Size(size_t bytes) {
  char buf[32];
  if (bytes < (size_t(1) << 20))
    std::snprintf(buf, sizeof buf, "%.1f KiB", double(bytes) / 1024);
  else
    std::snprintf(buf, sizeof buf, "%.1f MiB", double(bytes) / (1 << 20));
  return buf;
}

std::atomic<size_t> g_allocated_bytes{0};

}  // namespace

size_t AllocatedBytes() { return g_allocated_bytes.load(); }

void FaultInjection::At(Site site, const char* call) {
  static const FaultPlan plan = ReadFaultPlan();
  if (plan.site < 0) return;
  static std::atomic<long> counts[2];
  long n = ++counts[site];
  if (plan.site == site && n == plan.call)
    throw cl::Error(site == kAlloc ? CL_MEM_OBJECT_ALLOCATION_FAILURE : CL_OUT_OF_RESOURCES, call);
}

cl::Buffer AllocateBuffer(DeviceContext& dc, cl_mem_flags flags, size_t bytes, const std::string& what,
                          const void* host) {
  bytes = std::max<size_t>(bytes, 16);  // an empty array still gets a valid buffer
  if (dc.info.max_alloc > 0 && bytes > dc.info.max_alloc)
    throw DeviceError("allocating " + what + " (" + Size(bytes) + "): more than the device's largest allocation (" +
                      Size(dc.info.max_alloc) + " on " + dc.info.name + ")");
  try {
    FaultInjection::At(FaultInjection::kAlloc, "clCreateBuffer");
    if (host) flags |= CL_MEM_COPY_HOST_PTR;
    cl::Buffer b(dc.context, flags, bytes, const_cast<void*>(host));
    g_allocated_bytes += bytes;
    return b;
  } catch (const cl::Error& e) {
    throw ClFailure("allocating " + what + " (" + Size(bytes) + ")", e);
  }
}

void EnqueueKernel(DeviceContext& dc, const cl::Kernel& kernel, size_t items, size_t local, const std::string& what) {
  size_t global = (items + local - 1) / local * local;
  try {
    FaultInjection::At(FaultInjection::kLaunch, "clEnqueueNDRangeKernel");
    dc.queue.enqueueNDRangeKernel(kernel, cl::NullRange, cl::NDRange(global), cl::NDRange(local));
  } catch (const cl::Error& e) {
    throw ClFailure("running " + what, e);
  }
}

void RunKernel(DeviceContext& dc, const cl::Kernel& kernel, size_t items, size_t local, const std::string& what) {
  EnqueueKernel(dc, kernel, items, local, what);
  try {
    dc.queue.finish();
  } catch (const cl::Error& e) {
    throw ClFailure("running " + what, e);
  }
}

BoundedLaunches::BoundedLaunches(size_t items, size_t local, double target_seconds)
    : items_((items + local - 1) / local * local), local_(local), chunk_(items_), target_(target_seconds) {}

size_t BoundedLaunches::NextChunk(size_t chunk, double seconds, double target, size_t local, size_t items) {
  double want = seconds > 0 ? double(chunk) * target / seconds : 2.0 * double(chunk);
  want = std::clamp(want, 0.5 * double(chunk), 2.0 * double(chunk));
  size_t groups = std::max<size_t>(1, size_t(want / double(local)));
  return std::min(items, groups * local);
}

void BoundedLaunches::Run(DeviceContext& dc, const cl::Kernel& kernel, const std::string& what, long* launches,
                          double* longest_seconds) {
  for (size_t first = 0; first < items_;) {
    size_t n = std::min(chunk_, items_ - first);
    auto t0 = std::chrono::steady_clock::now();
    try {
      FaultInjection::At(FaultInjection::kLaunch, "clEnqueueNDRangeKernel");
      dc.queue.enqueueNDRangeKernel(kernel, cl::NDRange(first), cl::NDRange(n), cl::NDRange(local_));
      dc.queue.finish();
    } catch (const cl::Error& e) {
      throw ClFailure("running " + what, e);
    }
    double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++*launches;
    *longest_seconds = std::max(*longest_seconds, dt);
    // Only a full-size launch says how long a full chunk takes.
    if (n == chunk_) chunk_ = NextChunk(chunk_, dt, target_, local_, items_);
    first += n;
  }
}

}  // namespace selmlt
