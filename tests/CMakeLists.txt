# One GoogleTest executable per label: tests/unit, tests/convergence, tests/stress.
# `ctest -L unit` runs the quick subset; plain `ctest` runs everything.
find_package(GTest REQUIRED)
include(GoogleTest)
set(SELMLT_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "The shared/ folder beside the checkout")
foreach(label unit convergence stress)
  file(GLOB SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${label}/*.cpp)
  if(SRC)
    add_executable(test_${label} ${SRC} ${CMAKE_CURRENT_SOURCE_DIR}/support/test_support.cpp
                   ${CMAKE_CURRENT_SOURCE_DIR}/support/scene_builder.cpp
                   ${CMAKE_CURRENT_SOURCE_DIR}/support/checked_render.cpp)
    target_include_directories(test_${label} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
    target_link_libraries(test_${label} PRIVATE selmlt_core GTest::gtest GTest::gtest_main)
    target_compile_definitions(test_${label} PRIVATE
      SELMLT_SHARED_DIR="${SELMLT_SHARED_DIR}" SELMLT_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
      SELMLT_BINARY="$<TARGET_FILE:selmlt>")
    add_dependencies(test_${label} selmlt)
    gtest_discover_tests(test_${label} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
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
  set_tests_properties(Scenes.CheckCommittedScenes Scenes.GeneratorReproducesCommittedFiles PROPERTIES LABELS unit)
endif()
