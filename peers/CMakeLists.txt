# The libraries we compare ourselves with, behind interfaces that name none of their types.
find_package(PCL 1.10 QUIET COMPONENTS common filters registration)
if(PCL_FOUND)
  # Compiled with PCL's flags only: Debian's PCL is built for baseline x86-64, and Eigen's
  # alignment (part of the ABI) differs under -march=native.
  add_library(sc_pcl_peer STATIC pcl_peer.cpp)
  target_include_directories(sc_pcl_peer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} PRIVATE ${PCL_INCLUDE_DIRS})
  target_compile_definitions(sc_pcl_peer PRIVATE ${PCL_DEFINITIONS})
  target_link_libraries(sc_pcl_peer PRIVATE ${PCL_LIBRARIES})
elseif(SC_REQUIRE_PEERS)
  message(FATAL_ERROR "PCL 1.10 or later (Debian: libpcl-dev) was not found, and the tests and "
          "the bench compare with it: install it (scripts/install-deps.sh does), or configure "
          "with -DSC_REQUIRE_PEERS=OFF to build without the comparisons with PCL")
else()
  message(WARNING "PCL not found: the comparisons with PCL are left out (SC_REQUIRE_PEERS=OFF)")
endif()

# Debian's OctoMap (serial), for the occupancy comparisons.
find_package(octomap QUIET)
if(octomap_FOUND)
  add_library(sc_octomap_peer STATIC octomap_peer.cpp)
  target_include_directories(sc_octomap_peer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                             PRIVATE ${OCTOMAP_INCLUDE_DIRS})
  target_link_libraries(sc_octomap_peer PRIVATE ${OCTOMAP_LIBRARIES})
elseif(SC_REQUIRE_PEERS)
  message(FATAL_ERROR "OctoMap (Debian: liboctomap-dev) was not found, and the tests and the "
          "bench compare with it: install it (scripts/install-deps.sh does), or configure with "
          "-DSC_REQUIRE_PEERS=OFF to build without the comparisons with OctoMap")
else()
  message(WARNING "OctoMap not found: the comparisons with OctoMap are left out "
          "(SC_REQUIRE_PEERS=OFF)")
endif()
