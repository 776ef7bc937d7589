sc_add_test(sc_inserters_test SOURCES inserters_test.cpp LIBS sc_core)
# The rays against an analytic case and a brute-force segment walk: no peer needed.
sc_add_test(sc_occupancy_rays_test SOURCES occupancy_rays_test.cpp LIBS sc_core sc_sim)
# ... and against OctoMap (peers/: required where the tests are built, unless SC_REQUIRE_PEERS
# is OFF, which leaves the comparison out with a configure warning).
if(TARGET sc_octomap_peer)
  sc_add_test(sc_occupancy_octomap_test SOURCES occupancy_octomap_test.cpp
              LIBS sc_core sc_sim sc_octomap_peer)
endif()
