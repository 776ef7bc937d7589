# sc_app: applications around the core: the simulated cell's devices, the module registry, YAML
# applications, sources, the runner (real time, stepped, record and replay).
find_package(yaml-cpp REQUIRED)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)

# The demo's applications, compiled in so the binary runs from any directory.
sc_embed_text(${PROJECT_SOURCE_DIR}/configs/cell.yaml SC_CELL_YAML_TEXT embedded_cell.cpp.in
              ${CMAKE_CURRENT_BINARY_DIR}/embedded_cell.cpp)
sc_embed_text(${PROJECT_SOURCE_DIR}/configs/monitor.yaml SC_MONITOR_YAML_TEXT embedded_monitor.cpp.in
              ${CMAKE_CURRENT_BINARY_DIR}/embedded_monitor.cpp)

add_library(sc_app
  application.cpp
  cell_devices.cpp
  config_error.cpp
  cycle_report.cpp
  frame_stamps.cpp
  model_snapshot.cpp
  recorder.cpp
  registry.cpp
  ros2_bridge.cpp
  ros2_outputs.cpp
  runner.cpp
  scan.cpp
  scan_icp.cpp
  safety_config.cpp
  sources.cpp
  validate.cpp
  yaml_reader.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/embedded_cell.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/embedded_monitor.cpp)
target_include_directories(sc_app PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(sc_app PUBLIC sc_core sc_io sc_ros2 sc_sim sc_safety sc_robot yaml-cpp fmt::fmt Threads::Threads
                      PRIVATE sc_flags)
