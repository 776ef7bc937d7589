sc_add_test(sc_robot_test
  SOURCES
    robot_model_test.cpp
    joint_history_test.cpp
    simulated_controller_test.cpp
  LIBS sc_robot sc_sim)
