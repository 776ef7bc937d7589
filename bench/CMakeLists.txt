find_package(benchmark REQUIRED)

if(NOT TARGET sc_pcl_peer)
  message(STATUS "sc_core_bench needs PCL to race against: skipped")
  return()
endif()

add_executable(sc_core_bench core_bench.cpp)
target_link_libraries(sc_core_bench PRIVATE sc_core sc_sim sc_pcl_peer sc_flags benchmark::benchmark)

# The simulated cell's sensor renders (needs no peer).
add_executable(sc_sim_bench sim_bench.cpp)
target_link_libraries(sc_sim_bench PRIVATE sc_sim sc_flags benchmark::benchmark)
