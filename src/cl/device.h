// OpenCL platforms and devices: listing, choosing (--device, SELMLT_DEVICE), and the
// context and queue a render runs on.
#pragma once

#include "cl/cl.h"

#include <string>
#include <vector>

namespace selmlt {

struct DeviceInfo {
  int index = 0;  // position in ListDevices()
  cl::Platform platform;
  cl::Device device;
  std::string platform_name, platform_version;
  std::string name, vendor, version, driver_version;
  bool is_gpu = false;
  int compute_units = 0;
  size_t global_memory = 0, max_alloc = 0;
  std::string Describe() const;  // one line
};

// Every device of every platform, in a stable order. Empty when there is none (no
// platform, or the ICD loader finds no driver).
std::vector<DeviceInfo> ListDevices();

// The device for a spec: "" (then SELMLT_DEVICE, then the default), an index into
// ListDevices(), or a case-insensitive substring of "platform device" names. The default
// is the first GPU, else the first device. Throws DeviceError when none matches or none
// exists.
DeviceInfo ChooseDevice(const std::string& spec);
// The devices of --devices: "all", or a comma-separated list of specs as above ("" = the
// one device ChooseDevice("") gives). Throws DeviceError naming a spec that matches none,
// std::invalid_argument for an empty entry or a device named twice (a bad option).
std::vector<DeviceInfo> ChooseDevices(const std::string& spec);
int DefaultDeviceIndex(const std::vector<DeviceInfo>& devices);

// A device with its context and in-order queue.
struct DeviceContext {
  DeviceInfo info;
  cl::Context context;
  cl::CommandQueue queue;
  explicit DeviceContext(const DeviceInfo& info);
};

}  // namespace selmlt
