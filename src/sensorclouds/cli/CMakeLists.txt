find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)

add_library(sc_cli_lib STATIC demo_command.cpp origin_option.cpp status_line.cpp voxelize_command.cpp
                              run_command.cpp replay_command.cpp describe_command.cpp
                              monitor_command.cpp validate_command.cpp validate_report.cpp
                              bench_stats.cpp view_option.cpp node_command.cpp)
target_include_directories(sc_cli_lib PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(sc_cli_lib PUBLIC sc_core sc_io sc_sim sc_tools sc_app sc_view CLI11::CLI11 fmt::fmt PRIVATE sc_flags)

# The allocation counter replaces operator new/delete and malloc for the whole executable it is
# linked into: an object library, so its replacements always reach the link. Sanitizers bring
# their own allocator, so there it only keeps its interface (and counts nothing).
add_library(sc_alloc_counter OBJECT alloc_counter.cpp)
target_include_directories(sc_alloc_counter PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(sc_alloc_counter PRIVATE sc_flags PUBLIC TBB::tbb)
if(SC_SANITIZE)
  target_compile_definitions(sc_alloc_counter PRIVATE SC_ALLOC_COUNTER_REPLACE=0)
else()
  target_compile_definitions(sc_alloc_counter PRIVATE SC_ALLOC_COUNTER_REPLACE=1)
endif()

# `sensorclouds bench`: the peers are optional (peers/, configured after this folder, builds what
# it finds), hence the generator expressions.
add_library(sc_cli_bench STATIC bench_cell.cpp bench_dds.cpp bench_monitor.cpp bench_view.cpp bench_command.cpp bench_icp.cpp
                                bench_occupancy.cpp bench_progress.cpp bench_report.cpp
                                bench_workloads.cpp)
target_link_libraries(sc_cli_bench PUBLIC sc_cli_lib
  PRIVATE sc_flags $<TARGET_NAME_IF_EXISTS:sc_pcl_peer> $<TARGET_NAME_IF_EXISTS:sc_octomap_peer>)
target_compile_definitions(sc_cli_bench PRIVATE
  SC_HAVE_PCL_PEER=$<TARGET_EXISTS:sc_pcl_peer> SC_HAVE_OCTOMAP_PEER=$<TARGET_EXISTS:sc_octomap_peer>)

add_executable(sensorclouds main.cpp)
target_link_libraries(sensorclouds PRIVATE sc_cli_bench sc_cli_lib sc_alloc_counter sc_flags)
