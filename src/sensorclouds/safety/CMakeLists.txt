# sc_safety: the HRC safety monitor's logic: critical regions (fixed, on a robot link, sized by
# ISO/TS 15066 speed and separation monitoring), ROI point clusters, detection capability,
# the RUN / SLOW / STOP decision and the fail-safe watchdog. Uses core and robot; knows nothing
# of files, DDS or the viewer. The static world's ICP searches its neighbours with nanoflann
# (header-only, used in icp.cpp alone).
find_package(fmt REQUIRED)
find_package(nanoflann REQUIRED)
add_library(sc_safety
  cluster_count.cpp
  decision.cpp
  monitor.cpp
  detection_capability.cpp
  icp.cpp
  region.cpp
  static_world.cpp
  view_mask.cpp
  watchdog.cpp)
target_include_directories(sc_safety PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(sc_safety PUBLIC sc_core sc_robot Eigen3::Eigen
                      PRIVATE fmt::fmt nanoflann::nanoflann sc_flags)
