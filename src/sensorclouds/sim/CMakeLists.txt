# sc_sim: deterministic CPU ray casting of simple robot-cell scenes (shapes, scene, sensors) and
# the benchmark cloud the project measures itself with.
add_library(sc_sim
  back_projection.cpp
  bench_scene.cpp
  bvh.cpp
  depth_camera.cpp
  frustum.cpp
  points.cpp
  props.cpp
  scene.cpp
  shapes.cpp)
target_include_directories(sc_sim PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(sc_sim PUBLIC Eigen3::Eigen PRIVATE sc_flags)
