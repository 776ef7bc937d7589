sc_add_test(sc_inserters_test SOURCES inserters_test.cpp LIBS sc_core)
find_package(octomap QUIET)
if(octomap_FOUND)
  sc_add_test(sc_occupancy_rays_test SOURCES occupancy_rays_test.cpp LIBS sc_core sc_sim
              ${OCTOMAP_LIBRARIES})
  target_include_directories(sc_occupancy_rays_test PRIVATE ${OCTOMAP_INCLUDE_DIRS})
else()
  message(STATUS "OctoMap not found: the occupancy comparison test is skipped")
endif()
