# YAML applications, the module registry, sources, the runner (record and replay), and the
# `demo` / `run` / `replay` / `describe` commands through the binary.
sc_add_test(sc_app_test
  SOURCES yaml_errors_test.cpp registry_test.cpp yaml_vs_cpp_test.cpp record_replay_test.cpp
          describe_test.cpp sources_test.cpp recording_test.cpp
  LIBS sc_app)

sc_add_test(sc_monitor_test SOURCES monitor_test.cpp LIBS sc_app)
sc_add_test(sc_validate_test SOURCES validate_test.cpp LIBS sc_app)
sc_add_test(sc_scan_icp_test SOURCES scan_icp_test.cpp LIBS sc_app)
# It replaces malloc to count allocations, which a sanitizer's allocator forbids.
if(NOT SC_SANITIZE)
  sc_add_test(sc_monitor_no_allocation_test SOURCES monitor_no_allocation_test.cpp
              LIBS sc_app sc_alloc_counter)
endif()
target_compile_definitions(sc_app_test PRIVATE SC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

sc_add_test(sc_app_cli_test SOURCES cli_test.cpp LIBS sc_app)
target_compile_definitions(sc_app_cli_test PRIVATE
  SC_SENSORCLOUDS_EXE="$<TARGET_FILE:sensorclouds>" SC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(sc_app_cli_test sensorclouds)

# The commands end to end, as a user runs them (from another directory, so the demo's
# application must be the one compiled in).
add_test(NAME sc_demo_runs_2s COMMAND sensorclouds demo --duration 2
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
add_test(NAME sc_run_cell_yaml_1s COMMAND sensorclouds run ${PROJECT_SOURCE_DIR}/configs/cell.yaml
         --duration 1)
