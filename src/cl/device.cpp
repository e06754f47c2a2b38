#include "cl/device.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <mutex>
#include <sstream>
#include <stdexcept>

namespace selmlt {

namespace {
std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}
std::string Trim(std::string s) {
  while (!s.empty() && (s.back() == '\0' || std::isspace((unsigned char)s.back()))) s.pop_back();
  return s;
}
// PoCL compiles a kernel again at its first launch for every (local size, zero global offset,
// grid under 65536 items) it meets, seconds each for our megakernels, and a render meets
// several (chunked launches, a trial's bootstrap smaller than the whole one); its generic
// work-group function is built with the program and runs as fast. Unset, PoCL's choice is
// turned off here, before any platform exists; a value the user set stays.
// Measurements: bench/RESULTS.md "PoCL's launch-time compiles".
// Once per process: setenv is not safe beside other threads' getenv.
void PreferGenericWorkGroupFunctions() {
  static std::once_flag once;
  std::call_once(once, [] { setenv("POCL_WORK_GROUP_SPECIALIZATION", "0", /*overwrite=*/0); });
}
}  // namespace

std::string DeviceInfo::Describe() const {
  std::ostringstream o;
  o << name << " [" << platform_name << "] " << (is_gpu ? "GPU" : "CPU/other") << ", " << compute_units
    << " compute units, " << (global_memory >> 20) << " MiB, " << version << ", driver " << driver_version;
  return o.str();
}

std::vector<DeviceInfo> ListDevices() {
  std::vector<DeviceInfo> out;
  std::vector<cl::Platform> platforms;
  PreferGenericWorkGroupFunctions();
  try {
    cl::Platform::get(&platforms);
  } catch (const cl::Error&) {
    return out;  // no platform (CL_PLATFORM_NOT_FOUND_KHR from the ICD loader)
  }
  for (auto& p : platforms) {
    std::vector<cl::Device> devices;
    try {
      p.getDevices(CL_DEVICE_TYPE_ALL, &devices);
    } catch (const cl::Error&) {
      continue;
    }
    for (auto& d : devices) {
      DeviceInfo info;
      info.index = int(out.size());
      info.platform = p;
      info.device = d;
      info.platform_name = Trim(p.getInfo<CL_PLATFORM_NAME>());
      info.platform_version = Trim(p.getInfo<CL_PLATFORM_VERSION>());
      info.name = Trim(d.getInfo<CL_DEVICE_NAME>());
      info.vendor = Trim(d.getInfo<CL_DEVICE_VENDOR>());
      info.version = Trim(d.getInfo<CL_DEVICE_VERSION>());
      info.driver_version = Trim(d.getInfo<CL_DRIVER_VERSION>());
      info.is_gpu = (d.getInfo<CL_DEVICE_TYPE>() & CL_DEVICE_TYPE_GPU) != 0;
      info.compute_units = int(d.getInfo<CL_DEVICE_MAX_COMPUTE_UNITS>());
      info.global_memory = size_t(d.getInfo<CL_DEVICE_GLOBAL_MEM_SIZE>());
      info.max_alloc = size_t(d.getInfo<CL_DEVICE_MAX_MEM_ALLOC_SIZE>());
      out.push_back(info);
    }
  }
  return out;
}

int DefaultDeviceIndex(const std::vector<DeviceInfo>& devices) {
  for (auto& d : devices)
    if (d.is_gpu) return d.index;
  return devices.empty() ? -1 : 0;
}

DeviceInfo ChooseDevice(const std::string& spec_in) {
  std::string spec = spec_in;
  if (spec.empty())
    if (const char* env = std::getenv("SELMLT_DEVICE")) spec = env;
  auto devices = ListDevices();
  if (devices.empty())
    throw DeviceError(
        "no OpenCL device found (no platform or driver is installed; on Debian: apt-get install pocl-opencl-icd)");
  if (spec.empty()) return devices[DefaultDeviceIndex(devices)];
  bool numeric = !spec.empty() && std::all_of(spec.begin(), spec.end(), [](unsigned char c) { return std::isdigit(c); });
  if (numeric) {
    long i = std::strtol(spec.c_str(), nullptr, 10);
    if (i >= 0 && i < long(devices.size())) return devices[i];
    throw DeviceError("no OpenCL device with index " + spec + " (there are " + std::to_string(devices.size()) +
                      "; see 'selmlt devices')");
  }
  std::string want = Lower(spec);
  for (auto& d : devices)
    if (Lower(d.platform_name + " " + d.name).find(want) != std::string::npos) return d;
  throw DeviceError("no OpenCL device matches '" + spec + "' (see 'selmlt devices')");
}

std::vector<DeviceInfo> ChooseDevices(const std::string& spec) {
  if (spec.empty()) return {ChooseDevice("")};
  if (Lower(spec) == "all") {
    auto devices = ListDevices();
    if (devices.empty()) return {ChooseDevice("")};  // throws the usual error
    return devices;
  }
  std::vector<DeviceInfo> out;
  size_t start = 0;
  while (start <= spec.size()) {
    size_t comma = spec.find(',', start);
    std::string one = spec.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    // A malformed list is a bad option (exit 2), not a device failure.
    if (one.empty()) throw std::invalid_argument("--devices " + spec + ": an empty device in the list");
    DeviceInfo d = ChooseDevice(one);
    for (const DeviceInfo& o : out)
      if (o.index == d.index)
        throw std::invalid_argument("--devices " + spec + ": device " + std::to_string(d.index) + " is named twice");
    out.push_back(d);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

DeviceContext::DeviceContext(const DeviceInfo& i) : info(i) {
  try {
    context = cl::Context(info.device);
    queue = cl::CommandQueue(context, info.device);
  } catch (const cl::Error& e) {
    throw ClFailure("creating an OpenCL context on " + info.name, e);
  }
}

}  // namespace selmlt
