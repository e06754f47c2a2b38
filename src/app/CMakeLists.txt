file(GLOB SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(selmlt ${SRC})
target_link_libraries(selmlt PRIVATE selmlt_core)
install(TARGETS selmlt)
