# The live viewer: its server and feed in C++, then through the binary with Foxglove's own client
# library and with headless Chromium driving the page (the npm packages the build installed).
find_package(Boost 1.74 REQUIRED)
sc_add_test(sc_view_server_test SOURCES server_test.cpp LIBS sc_view_server Boost::headers)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(sc_view_server_test PRIVATE -Wno-maybe-uninitialized)  # as sc_view_server
endif()
sc_add_test(sc_view_feed_test SOURCES feed_test.cpp LIBS sc_view)

find_program(SC_NODE_FOR_TESTS node REQUIRED)
foreach(t foxglove_channels bad_clients page)
  add_test(NAME sc_view_${t}
           COMMAND ${SC_NODE_FOR_TESTS} ${CMAKE_CURRENT_SOURCE_DIR}/${t}.test.mjs $<TARGET_FILE:sensorclouds>)
  set_tests_properties(sc_view_${t} PROPERTIES
    ENVIRONMENT "SC_WEB_MODULES=${SC_WEB_MODULES};SC_TEST_OUT=${CMAKE_CURRENT_BINARY_DIR}"
    TIMEOUT 180 RESOURCE_LOCK sc_view_cpu)
endforeach()
find_package(nlohmann_json 3.10 REQUIRED)
target_link_libraries(sc_view_feed_test PRIVATE nlohmann_json::nlohmann_json)
# The page test follows the demo's story in real time: alone, so that a loaded machine does not
# make the sensors' frames late (the monitor then stops for stale sensors, as it must).
set_tests_properties(sc_view_page PROPERTIES RUN_SERIAL TRUE)
