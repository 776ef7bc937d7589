# The ROS 2 tests include their shared headers as tests/ros2/....
include_directories(${PROJECT_SOURCE_DIR})

# Fast CDR (eProsima's, Fast DDS's serializer) encodes the reference messages independently of
# Cyclone DDS's CDR stream that sc_ros2 uses.
find_package(fastcdr CONFIG REQUIRED)
find_package(fmt REQUIRED)
sc_add_test(sc_ros2_messages_test SOURCES messages_test.cpp LIBS sc_ros2 fastcdr fmt::fmt)

# The transport: a second process (sc_ros2_peer) publishes over loopback.
add_executable(sc_ros2_peer peer.cpp)
target_link_libraries(sc_ros2_peer PRIVATE sc_ros2 sc_flags)
sc_add_test(sc_ros2_dds_test SOURCES dds_test.cpp LIBS sc_ros2 fmt::fmt)
target_compile_definitions(sc_ros2_dds_test PRIVATE SC_ROS2_PEER="$<TARGET_FILE:sc_ros2_peer>")
add_dependencies(sc_ros2_dds_test sc_ros2_peer)

# `sensorclouds node`: three sensor nodes and the monitor node as processes on loopback. It
# runs alone: under a parallel suite's load, frames go stale for reasons of their own.
add_executable(sc_node_split_test split_test.cpp)
target_link_libraries(sc_node_split_test PRIVATE fmt::fmt sc_flags GTest::gtest_main GTest::gmock)
gtest_discover_tests(sc_node_split_test DISCOVERY_TIMEOUT 60 PROPERTIES RUN_SERIAL TRUE)
target_compile_definitions(sc_node_split_test PRIVATE
  SC_SENSORCLOUDS_EXE="$<TARGET_FILE:sensorclouds>" SC_TEST_OUT="${CMAKE_CURRENT_BINARY_DIR}")
add_dependencies(sc_node_split_test sensorclouds)

sc_add_test(sc_topic_source_test SOURCES topic_source_test.cpp LIBS sc_app)

# Interoperation with Fast DDS (Debian's libfastrtps-dev), ROS 2's default middleware: a peer
# program of that vendor publishes and subscribes; the test spawns it.
find_package(fastrtps CONFIG REQUIRED)
add_executable(sc_fastdds_peer fastdds_peer.cpp)
target_link_libraries(sc_fastdds_peer PRIVATE fastrtps fastcdr)
sc_add_test(sc_fastdds_test SOURCES fastdds_test.cpp LIBS sc_app)
target_compile_definitions(sc_fastdds_test PRIVATE SC_FASTDDS_PEER="$<TARGET_FILE:sc_fastdds_peer>")
add_dependencies(sc_fastdds_test sc_fastdds_peer)

sc_add_test(sc_bag_source_test SOURCES bag_source_test.cpp LIBS sc_app)

sc_add_test(sc_ros2_outputs_test SOURCES outputs_test.cpp LIBS sc_app)
