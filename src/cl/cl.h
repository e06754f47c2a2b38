// The OpenCL C++ bindings as this project uses them: exceptions on, OpenCL 1.2 API.
#pragma once
#ifndef CL_HPP_ENABLE_EXCEPTIONS
#define CL_HPP_ENABLE_EXCEPTIONS
#endif
#include <CL/opencl.hpp>
#include <CL/cl_ext.h>

#include <stdexcept>
#include <string>

namespace selmlt {

// An OpenCL failure the user must hear about: no device, a build error, an allocation
// or launch that failed. what() is one line.
struct DeviceError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// "CL_OUT_OF_RESOURCES" etc. for an OpenCL error code.
const char* ClErrorName(int code);
// DeviceError for a cl::Error, with what was being done: "<doing>: <call> failed (<name>)".
DeviceError ClFailure(const std::string& doing, const cl::Error& e);

}  // namespace selmlt
