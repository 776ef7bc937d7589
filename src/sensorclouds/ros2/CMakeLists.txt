# sc_ros2: ROS 2 messages as ROS 2's DDS middlewares put them on the wire (XCDR1 of @final
# types named sensor_msgs::msg::dds_::PointCloud2_ and so on), their conversion to and from
# frames, and a transport on Cyclone DDS (its C API). No ROS installation is needed.
find_package(CycloneDDS CONFIG REQUIRED)
find_program(SC_IDLC idlc REQUIRED)  # Debian's cyclonedds-tools

# The message types: idlc compiles each IDL file to C (types and topic descriptors).
set(idl_dir ${CMAKE_CURRENT_SOURCE_DIR}/idl)
set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
file(MAKE_DIRECTORY ${gen_dir}/sensorclouds/ros2/idl)
set(idl_files builtin_interfaces std_msgs sensor_msgs geometry_msgs tf2_msgs diagnostic_msgs
  sensorclouds_msgs)
set(idl_sources)
set(idl_inputs)
foreach(name IN LISTS idl_files)
  list(APPEND idl_inputs ${idl_dir}/${name}.idl)
endforeach()
foreach(name IN LISTS idl_files)
  set(out ${gen_dir}/sensorclouds/ros2/idl/${name})
  add_custom_command(OUTPUT ${out}.c ${out}.h
    COMMAND ${SC_IDLC} -I ${idl_dir} -o ${gen_dir}/sensorclouds/ros2/idl ${idl_dir}/${name}.idl
    DEPENDS ${idl_inputs}
    COMMENT "idlc ${name}.idl"
    VERBATIM)
  list(APPEND idl_sources ${out}.c)
endforeach()
add_library(sc_ros2_types STATIC ${idl_sources})
set_target_properties(sc_ros2_types PROPERTIES LINKER_LANGUAGE C POSITION_INDEPENDENT_CODE ON)
target_include_directories(sc_ros2_types PUBLIC ${gen_dir} ${gen_dir}/sensorclouds/ros2/idl)
target_link_libraries(sc_ros2_types PUBLIC CycloneDDS::ddsc)

add_library(sc_ros2
  cdr.cpp
  convert.cpp
  dds.cpp
  point_cloud2.cpp)
target_include_directories(sc_ros2 PUBLIC ${PROJECT_SOURCE_DIR}/src)
find_package(fmt REQUIRED)
target_link_libraries(sc_ros2 PUBLIC sc_core sc_ros2_types PRIVATE sc_flags fmt::fmt)
