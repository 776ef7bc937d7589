sc_add_test(sc_sim_test
  SOURCES
    shapes_test.cpp
    scene_test.cpp
    depth_camera_test.cpp
    bench_scene_test.cpp
  LIBS sc_sim)
sc_add_test(sc_sim_cell_test
  SOURCES
    arm_test.cpp
    person_test.cpp
    cell_caster_test.cpp
    cell_test.cpp
  LIBS sc_sim)
