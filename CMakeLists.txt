cmake_minimum_required(VERSION 3.20)
project(selmlt VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(SELMLT_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SELMLT_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(SELMLT_SANITIZE "Build host code with AddressSanitizer and UBSan" OFF)
# The libFuzzer target on the scene loader (tests/fuzz, built with clang under ASan and
# UBSan) and its short run in the test suite: AUTO where clang's libFuzzer works.
set(SELMLT_FUZZ AUTO CACHE STRING "Build the scene-loader fuzz target: AUTO, ON or OFF")
set_property(CACHE SELMLT_FUZZ PROPERTY STRINGS AUTO ON OFF)

if(SELMLT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(OpenCL REQUIRED)
# Debian 12's OpenImageIO CMake package references files that are not installed
# (tools, opencv headers); its pkg-config file is sound.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
find_package(TinyGLTF REQUIRED)
find_package(embree 3 REQUIRED)
find_package(Threads REQUIRED)
# MPI ranks (src/scale/team.cpp): with Open MPI from Debian (libopenmpi-dev) found, or
# SELMLT_MPI=ON to insist; without it selmlt runs one process with one or more devices.
set(SELMLT_MPI AUTO CACHE STRING "Build with MPI: AUTO, ON or OFF")
set_property(CACHE SELMLT_MPI PROPERTY STRINGS AUTO ON OFF)
if(NOT SELMLT_MPI STREQUAL "OFF")
  if(SELMLT_MPI STREQUAL "ON")
    find_package(MPI REQUIRED COMPONENTS CXX)
  else()
    find_package(MPI COMPONENTS CXX)
  endif()
endif()

# Kernel sources are embedded into the binary at build time (kernels/ -> a generated
# .cpp holding every file as a string), so an installed selmlt needs no source tree.
file(GLOB_RECURSE SELMLT_KERNEL_FILES CONFIGURE_DEPENDS
     ${CMAKE_SOURCE_DIR}/kernels/*.cl ${CMAKE_SOURCE_DIR}/kernels/*.h
     ${CMAKE_SOURCE_DIR}/include/selmlt/device_types.h ${CMAKE_SOURCE_DIR}/include/selmlt/sobol.h)
set(SELMLT_EMBEDDED ${CMAKE_BINARY_DIR}/generated/embedded_kernels.cpp)
string(REPLACE ";" "|" SELMLT_KERNEL_FILE_LIST "${SELMLT_KERNEL_FILES}")
add_custom_command(
  OUTPUT ${SELMLT_EMBEDDED}
  COMMAND ${CMAKE_COMMAND} -DOUT=${SELMLT_EMBEDDED} -DROOT=${CMAKE_SOURCE_DIR}
          "-DFILES=${SELMLT_KERNEL_FILE_LIST}" -P ${CMAKE_SOURCE_DIR}/cmake/embed_kernels.cmake
  DEPENDS ${SELMLT_KERNEL_FILES} ${CMAKE_SOURCE_DIR}/cmake/embed_kernels.cmake
  COMMENT "Embedding OpenCL kernel sources" VERBATIM)

# The renderer as a library; each folder of src/ adds its own sources.
add_library(selmlt_core STATIC ${SELMLT_EMBEDDED})
target_include_directories(selmlt_core PUBLIC ${CMAKE_SOURCE_DIR}/include ${CMAKE_SOURCE_DIR}/src)
target_compile_definitions(selmlt_core PUBLIC CL_TARGET_OPENCL_VERSION=120
                           CL_HPP_TARGET_OPENCL_VERSION=120 CL_HPP_MINIMUM_OPENCL_VERSION=120)
target_link_libraries(selmlt_core PUBLIC OpenCL::OpenCL PkgConfig::OIIO tinygltf
                      embree Threads::Threads)
target_compile_options(selmlt_core PRIVATE -Wall -Wextra -Wno-unused-parameter)
# Headers most of its files include (the OpenCL C++ bindings above all): parsed once.
target_precompile_headers(selmlt_core PRIVATE ${CMAKE_SOURCE_DIR}/src/cl/cl.h <selmlt/render.h>
                          <algorithm> <cmath> <cstdio> <cstring> <functional> <memory> <string> <vector>)

add_subdirectory(src/scene)
add_subdirectory(src/accel)
add_subdirectory(src/cl)
add_subdirectory(src/render)
add_subdirectory(src/image)
add_subdirectory(src/mask)
add_subdirectory(src/scale)
if(MPI_CXX_FOUND)
  message(STATUS "MPI: ${MPI_CXX_LIBRARIES}")
  target_link_libraries(selmlt_core PUBLIC MPI::MPI_CXX)
  target_compile_definitions(selmlt_core PUBLIC SELMLT_WITH_MPI=1)
  find_program(SELMLT_MPIEXEC NAMES mpirun mpiexec HINTS ${MPIEXEC_EXECUTABLE})
else()
  message(STATUS "MPI: not built (no MPI found, or SELMLT_MPI=OFF)")
endif()
add_subdirectory(src/app)

if(SELMLT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SELMLT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
