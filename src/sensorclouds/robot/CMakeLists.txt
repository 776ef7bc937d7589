# sc_robot: robot descriptions (URDF via urdfdom), forward kinematics (orocos-kdl), joint
# states, the RobotConnection the safety monitor talks to, and a simulated controller.
find_package(urdfdom REQUIRED)
find_package(orocos_kdl REQUIRED)

sc_embed_text(${PROJECT_SOURCE_DIR}/configs/robots/ur5.urdf SC_UR5_URDF_TEXT embedded_ur5.cpp.in
              ${CMAKE_CURRENT_BINARY_DIR}/embedded_ur5.cpp)

add_library(sc_robot
  robot_model.cpp
  simulated_controller.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/embedded_ur5.cpp)
target_include_directories(sc_robot PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_include_directories(sc_robot SYSTEM PRIVATE ${urdfdom_INCLUDE_DIRS} ${orocos_kdl_INCLUDE_DIRS})
target_link_libraries(sc_robot PUBLIC Eigen3::Eigen PRIVATE ${urdfdom_LIBRARIES} ${orocos_kdl_LIBRARIES} sc_flags)
