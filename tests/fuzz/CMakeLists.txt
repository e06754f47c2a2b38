# The libFuzzer target on the scene loader: its own CMake project, since it needs clang
# (-fsanitize=fuzzer) while the renderer may be built with gcc. Built by the main
# project when SELMLT_FUZZ allows it (tests/CMakeLists.txt), or by bench/fuzz.sh:
#   cmake -S tests/fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ && cmake --build build-fuzz
cmake_minimum_required(VERSION 3.20)
project(selmlt_fuzz LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
get_filename_component(SELMLT_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)

# The loader's sources as the renderer compiles them, plus tinygltf's implementation
# (so that the parser is instrumented too).
file(GLOB SCENE_SOURCES ${SELMLT_ROOT}/src/scene/*.cpp)
add_executable(fuzz_scene_loader fuzz_scene_loader.cpp tinygltf_impl.cpp ${SCENE_SOURCES})
target_include_directories(fuzz_scene_loader PRIVATE ${SELMLT_ROOT}/include ${SELMLT_ROOT}/src)
# Debian keeps stb in its own folder (libstb-dev).
find_path(STB_IMAGE_DIR stb_image.h PATH_SUFFIXES stb REQUIRED)
target_include_directories(fuzz_scene_loader PRIVATE ${STB_IMAGE_DIR})
set(FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer)
target_compile_options(fuzz_scene_loader PRIVATE ${FUZZ_FLAGS} -g)
target_link_options(fuzz_scene_loader PRIVATE ${FUZZ_FLAGS})
