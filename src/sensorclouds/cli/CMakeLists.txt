find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)

add_library(sc_cli_lib STATIC demo_command.cpp origin_option.cpp status_line.cpp voxelize_command.cpp)
target_include_directories(sc_cli_lib PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(sc_cli_lib PUBLIC sc_core sc_io sc_sim sc_tools CLI11::CLI11 fmt::fmt PRIVATE sc_flags)

add_executable(sensorclouds main.cpp)
target_link_libraries(sensorclouds PRIVATE sc_cli_lib sc_flags)
