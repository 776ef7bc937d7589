sc_add_test(sc_safety_test
  SOURCES
    ssm_test.cpp
    region_test.cpp
    cluster_count_test.cpp
    detection_capability_test.cpp
    decision_test.cpp
    watchdog_test.cpp
    static_world_test.cpp
    deviation_test.cpp
    view_mask_test.cpp
    icp_test.cpp
  LIBS sc_safety sc_sim)
# It replaces malloc to count allocations, which a sanitizer's allocator forbids.
if(NOT SC_SANITIZE)
  sc_add_test(sc_safety_no_allocation_test SOURCES no_allocation_test.cpp
              LIBS sc_safety sc_alloc_counter)
endif()
