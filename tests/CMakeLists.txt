# One GoogleTest executable per label: tests/unit, tests/convergence, tests/stress.
# `ctest -L unit` runs the quick subset; plain `ctest` runs everything.
find_package(GTest REQUIRED)
include(GoogleTest)
set(SELMLT_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "The shared/ folder beside the checkout")
foreach(label unit convergence stress)
  file(GLOB SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${label}/*.cpp)
  if(SRC)
    add_executable(test_${label} ${SRC} ${CMAKE_CURRENT_SOURCE_DIR}/support/test_support.cpp
                   ${CMAKE_CURRENT_SOURCE_DIR}/support/scene_builder.cpp)
    target_include_directories(test_${label} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
    target_link_libraries(test_${label} PRIVATE selmlt_core GTest::gtest GTest::gtest_main)
    target_compile_definitions(test_${label} PRIVATE
      SELMLT_SHARED_DIR="${SELMLT_SHARED_DIR}" SELMLT_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
      SELMLT_BINARY="$<TARGET_FILE:selmlt>")
    add_dependencies(test_${label} selmlt)
    gtest_discover_tests(test_${label} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
  endif()
endforeach()
