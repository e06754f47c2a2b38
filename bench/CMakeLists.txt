# Benchmarks: throughput (bench_throughput) and run time against error (scripts).

# bench_rays: ray throughput of the kernels' BVH traversal against Embree on the same
# rays (see bench/README.md). Shares the probe helpers with tests/unit/test_traversal.cpp.
set(SELMLT_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "The shared/ folder beside the checkout")
add_executable(bench_rays bench_rays.cpp)
target_include_directories(bench_rays PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
target_link_libraries(bench_rays PRIVATE selmlt_core)
target_compile_definitions(bench_rays PRIVATE SELMLT_SHARED_DIR="${SELMLT_SHARED_DIR}"
                           SELMLT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
