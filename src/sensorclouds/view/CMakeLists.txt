# sc_view: the live viewer. The WebSocket server (Boost.Beast, the Foxglove WebSocket protocol),
# the feed that turns an application's cycles into its channels, and the page (web/: three.js and
# Foxglove's client from npm, bundled at build time with esbuild, embedded in the library), so the
# binary serves everything it needs from one port.
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)
find_program(SC_NPM npm)
find_program(SC_NODE node)
if(NOT SC_NPM OR NOT SC_NODE)
  message(FATAL_ERROR "The viewer's page is built with Node.js and npm, which were not found: "
                      "install them (scripts/install-deps.sh does).")
endif()

# npm ci into the build tree (from the committed lock file), then the bundle.
set(web_src ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(web_dir ${CMAKE_CURRENT_BINARY_DIR}/web)
set(SC_WEB_MODULES ${web_dir}/node_modules CACHE INTERNAL "the viewer's npm packages (for tests)")
add_custom_command(
  OUTPUT ${web_dir}/npm-ci.stamp
  COMMAND ${CMAKE_COMMAND} -E make_directory ${web_dir}
  COMMAND ${CMAKE_COMMAND} -E copy ${web_src}/package.json ${web_src}/package-lock.json ${web_dir}
  COMMAND ${SC_NPM} ci --no-audit --no-fund --loglevel=error
  COMMAND ${CMAKE_COMMAND} -E touch ${web_dir}/npm-ci.stamp
  WORKING_DIRECTORY ${web_dir}
  DEPENDS ${web_src}/package.json ${web_src}/package-lock.json
  COMMENT "npm ci (the viewer's three.js, Foxglove client and test tools)")
set(web_outputs ${web_dir}/dist/index.html ${web_dir}/dist/app.js
    ${web_dir}/dist/schemas/foxglove.PointCloud.json
    ${web_dir}/dist/schemas/foxglove.SceneUpdate.json
    ${web_dir}/dist/schemas/foxglove.FrameTransforms.json)
add_custom_command(
  OUTPUT ${web_outputs}
  COMMAND ${SC_NODE} ${web_src}/build.mjs ${web_dir}/dist
  WORKING_DIRECTORY ${web_dir}
  DEPENDS ${web_dir}/npm-ci.stamp ${web_src}/build.mjs ${web_src}/main.js ${web_src}/index.html
  COMMENT "Bundling the viewer's page")
add_custom_target(sc_view_web DEPENDS ${web_outputs})

# The page and the schemas, compiled in with .incbin.
set(SC_VIEW_DIST ${web_dir}/dist)
set(SC_VIEW_SCHEMAS ${CMAKE_CURRENT_SOURCE_DIR}/schemas)
configure_file(assets.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/assets.cpp @ONLY)
set(schema_files ${SC_VIEW_SCHEMAS}/sensorclouds.SafetyState.json
    ${SC_VIEW_SCHEMAS}/sensorclouds.StageTimings.json ${SC_VIEW_SCHEMAS}/sensorclouds.SensorHealth.json)
set_source_files_properties(${CMAKE_CURRENT_BINARY_DIR}/assets.cpp PROPERTIES
  OBJECT_DEPENDS "${web_outputs};${schema_files}")

# The server, our client and the messages know nothing of applications (sc_view_server); the
# feed and the page's assets bring the application in (sc_view).
add_library(sc_view_server server.cpp client.cpp messages.cpp)
target_include_directories(sc_view_server PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(sc_view_server PUBLIC fmt::fmt Threads::Threads Eigen3::Eigen
                      PRIVATE Boost::headers nlohmann_json::nlohmann_json sc_flags)
# GCC 12 at -O2 reports Boost.Beast's own boost::optional as maybe uninitialised where its HTTP
# parser inlines into our code (a false positive, gone in GCC 13).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(sc_view_server PRIVATE -Wno-maybe-uninitialized)
endif()

add_library(sc_view cell_feed.cpp ${CMAKE_CURRENT_BINARY_DIR}/assets.cpp)
add_dependencies(sc_view sc_view_web)
target_link_libraries(sc_view PUBLIC sc_view_server sc_app PRIVATE sc_flags)
