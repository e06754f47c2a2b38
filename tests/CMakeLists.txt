# One GoogleTest executable per label: tests/unit, tests/convergence, tests/stress.
# `ctest -L unit` runs the quick subset; plain `ctest` runs everything.
find_package(GTest REQUIRED)
include(GoogleTest)
set(SELMLT_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "The shared/ folder beside the checkout")
# The support code, compiled once for the three executables (an object library, so that
# every object is linked as before). It holds the precompiled headers they all reuse.
add_library(selmlt_test_support OBJECT support/test_support.cpp support/scene_builder.cpp
            support/checked_render.cpp)
target_include_directories(selmlt_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(selmlt_test_support PUBLIC selmlt_core GTest::gtest)
target_compile_definitions(selmlt_test_support PUBLIC
  SELMLT_SHARED_DIR="${SELMLT_SHARED_DIR}" SELMLT_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  SELMLT_BINARY="$<TARGET_FILE:selmlt>" SELMLT_MPIEXEC="${SELMLT_MPIEXEC}")
# Headers most test files include: parsed once per build instead of once per file.
target_precompile_headers(selmlt_test_support PRIVATE
  <gtest/gtest.h> <selmlt/render.h> <selmlt/image.h> <selmlt/scene.h> <algorithm> <cmath>
  <cstdio> <cstdlib> <filesystem> <fstream> <map> <sstream> <string> <vector>)

# tests/unit files (names without .cpp) left out of test_unit, for a build that runs only
# some of its tests (scripts/sanitized-tests.sh); empty, the default: none.
set(SELMLT_UNIT_TESTS_LEFT_OUT "" CACHE STRING "tests/unit files not built into test_unit")
foreach(label unit convergence stress)
  file(GLOB SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${label}/*.cpp)
  if(label STREQUAL "unit")
    foreach(f ${SELMLT_UNIT_TESTS_LEFT_OUT})
      set(f ${CMAKE_CURRENT_SOURCE_DIR}/unit/${f}.cpp)
      if(NOT f IN_LIST SRC)
        message(FATAL_ERROR "SELMLT_UNIT_TESTS_LEFT_OUT: there is no ${f}")
      endif()
      list(REMOVE_ITEM SRC ${f})
    endforeach()
  endif()
  if(SRC)
    add_executable(test_${label} ${SRC})
    target_link_libraries(test_${label} PRIVATE selmlt_test_support selmlt_core GTest::gtest GTest::gtest_main)
    target_precompile_headers(test_${label} REUSE_FROM selmlt_test_support)
    # No build order on selmlt, which the Cli tests run (`all` and `unit_tests` build it),
    # so that the tests compile beside its main.cpp, the longest file of the build.
    # A hung test fails by its TIMEOUT instead of holding CI to its limit: ten times or
    # more the slowest test of the label on the slowest machine of our kind.
    set(_timeout 600)
    if(NOT label STREQUAL "unit")
      set(_timeout 1800)
    endif()
    gtest_discover_tests(test_${label} PROPERTIES LABELS ${label} TIMEOUT ${_timeout} DISCOVERY_TIMEOUT 60)
  endif()
endforeach()

# The project's scenes: the committed files are what the generator writes, and they pass
# the self-check (closed volumes, outward normals, emitters facing in, hidden bulbs).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND)
  add_test(NAME Scenes.CheckCommittedScenes COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/scenes/check_scenes.py)
  add_test(NAME Scenes.GeneratorReproducesCommittedFiles
           COMMAND ${CMAKE_COMMAND} -DPYTHON=${Python3_EXECUTABLE} -DSRC=${CMAKE_SOURCE_DIR}
                   -DOUT=${CMAKE_BINARY_DIR}/regenerated-scenes -P ${CMAKE_CURRENT_SOURCE_DIR}/support/compare_scenes.cmake)
  set_tests_properties(Scenes.CheckCommittedScenes Scenes.GeneratorReproducesCommittedFiles PROPERTIES LABELS unit TIMEOUT 300)
endif()

# The scene loader's libFuzzer target (tests/fuzz, its own CMake project: it needs clang's
# -fsanitize=fuzzer whatever compiler builds the renderer) and a short fuzz run as a unit
# test; without a clang whose libFuzzer links, the test is reported as skipped.
set(SELMLT_FUZZ_FOUND FALSE)
if(NOT SELMLT_FUZZ STREQUAL "OFF")
  find_program(SELMLT_FUZZ_CXX NAMES clang++ clang++-16 clang++-15 clang++-14)
  if(SELMLT_FUZZ_CXX)
    set(_probe ${CMAKE_BINARY_DIR}/fuzz-probe)
    file(WRITE ${_probe}/probe.cpp "#include <cstddef>\n#include <cstdint>\n"
         "extern \"C\" int LLVMFuzzerTestOneInput(const uint8_t*, size_t) { return 0; }\n")
    execute_process(COMMAND ${SELMLT_FUZZ_CXX} -fsanitize=fuzzer,address,undefined probe.cpp -o probe
                    WORKING_DIRECTORY ${_probe} RESULT_VARIABLE _probe_rc OUTPUT_QUIET ERROR_QUIET)
    if(_probe_rc EQUAL 0)
      set(SELMLT_FUZZ_FOUND TRUE)
    endif()
  endif()
  if(NOT SELMLT_FUZZ_FOUND AND SELMLT_FUZZ STREQUAL "ON")
    message(FATAL_ERROR "SELMLT_FUZZ=ON but no clang++ with libFuzzer (apt-get install clang)")
  endif()
endif()
if(SELMLT_FUZZ_FOUND)
  message(STATUS "Fuzz target: tests/fuzz with ${SELMLT_FUZZ_CXX}")
  include(ExternalProject)
  ExternalProject_Add(fuzz_scene_loader
    SOURCE_DIR ${CMAKE_SOURCE_DIR}/tests/fuzz
    BINARY_DIR ${CMAKE_BINARY_DIR}/fuzz
    CMAKE_ARGS -DCMAKE_CXX_COMPILER=${SELMLT_FUZZ_CXX} -DCMAKE_BUILD_TYPE=RelWithDebInfo
    INSTALL_COMMAND ""
    BUILD_ALWAYS ON)
  add_test(NAME Fuzz.SceneLoaderShortRun
           COMMAND bash ${CMAKE_SOURCE_DIR}/tests/fuzz/short_run.sh
                   ${CMAKE_BINARY_DIR}/fuzz/fuzz_scene_loader ${SELMLT_SHARED_DIR}
                   ${CMAKE_BINARY_DIR}/fuzz/short-run)
  set_tests_properties(Fuzz.SceneLoaderShortRun PROPERTIES LABELS unit TIMEOUT 300)
else()
  if(SELMLT_FUZZ STREQUAL "OFF")
    set(_why "SELMLT_FUZZ=OFF")
  else()
    set(_why "no clang++ whose -fsanitize=fuzzer links")
  endif()
  message(STATUS "Fuzz target: skipped (${_why})")
  add_test(NAME Fuzz.SceneLoaderShortRun COMMAND ${CMAKE_COMMAND} -E echo "skipped: ${_why}")
  set_tests_properties(Fuzz.SceneLoaderShortRun PROPERTIES LABELS unit TIMEOUT 60 SKIP_REGULAR_EXPRESSION "skipped:")
endif()

# What `ctest -L unit` runs, built in one go: `--target selmlt test_unit` would build one
# target after the other.
add_custom_target(unit_tests)
add_dependencies(unit_tests selmlt test_unit)
if(SELMLT_FUZZ_FOUND)
  add_dependencies(unit_tests fuzz_scene_loader)
endif()
