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
  LIBS sc_safety)
