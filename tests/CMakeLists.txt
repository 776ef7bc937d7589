find_package(GTest REQUIRED)
include(GoogleTest)

# Shared fixtures (scene generators, reference implementations) for every test binary.
add_library(sc_test_fixtures INTERFACE)
target_include_directories(sc_test_fixtures INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(sc_test_fixtures INTERFACE
  SC_SHARED_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data")

# sc_add_test(NAME SOURCES... LIBS ...)
function(sc_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} sc_test_fixtures sc_flags GTest::gtest_main GTest::gmock)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(core)
add_subdirectory(modules)
add_subdirectory(io)
add_subdirectory(ros2)
add_subdirectory(robot)
add_subdirectory(safety)
add_subdirectory(sim)
add_subdirectory(tools)
add_subdirectory(cli)
add_subdirectory(app)
add_subdirectory(system)
add_subdirectory(view)
