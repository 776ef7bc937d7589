# sc_sim: deterministic CPU ray casting of simple robot-cell scenes (shapes, scene, sensors) and
# the benchmark cloud the project measures itself with.
add_library(sc_sim
  arm.cpp
  back_projection.cpp
  bench_scene.cpp
  bvh.cpp
  cell.cpp
  cell_caster.cpp
  cell_clouds.cpp
  cell_layout.cpp
  cell_rgbd_camera.cpp
  depth_camera.cpp
  frustum.cpp
  laser_scanner.cpp
  person.cpp
  points.cpp
  props.cpp
  scene.cpp
  shapes.cpp
  thermal_camera.cpp)
target_include_directories(sc_sim PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(sc_sim PUBLIC sc_robot Eigen3::Eigen PRIVATE sc_flags)
