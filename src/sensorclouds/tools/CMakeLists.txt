# Tools built from the core and IO, used by the CLI and tested on their own.
add_library(sc_tools voxelize.cpp)
target_include_directories(sc_tools PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(sc_tools PUBLIC sc_core PRIVATE sc_flags)
