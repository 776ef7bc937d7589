# The core: grid, fields, contracts, pipeline and the built-in modules (../modules).
# Depends on maths (Eigen) only; its thread pool is its own (executor.hpp).
add_library(sc_core
  block_store.cpp
  device.cpp
  executor.cpp
  frame_buffer.cpp
  grid.cpp
  pipeline.cpp
  projection_visibility.cpp
  ray_lanes.cpp
  sensor_cloud.cpp
  stage_timer.cpp)
target_include_directories(sc_core PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(sc_core PUBLIC Eigen3::Eigen Threads::Threads PRIVATE sc_flags)
target_compile_options(sc_core PUBLIC -fno-trapping-math)
