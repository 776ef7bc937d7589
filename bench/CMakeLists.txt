find_package(benchmark REQUIRED)
find_package(PCL 1.10 QUIET COMPONENTS common filters)

if(NOT PCL_FOUND)
  message(STATUS "PCL not found: the benchmarks that race it are skipped")
  return()
endif()

# PCL-facing code in its own target, compiled with PCL's flags only: Debian's PCL is built for
# baseline x86-64, and Eigen's alignment differs under -march=native.
add_library(sc_pcl_peer STATIC peers/pcl_peer.cpp)
target_include_directories(sc_pcl_peer PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(sc_pcl_peer PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(sc_pcl_peer PRIVATE ${PCL_LIBRARIES})

add_executable(sc_core_bench core_bench.cpp)
target_include_directories(sc_core_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sc_core_bench PRIVATE sc_core sc_sim sc_pcl_peer sc_flags benchmark::benchmark)
