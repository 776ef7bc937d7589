# The bench command's logic: statistics, the allocation counter, the OctoMap agreement, the JSON
# report, and one short bench run through the command line.
sc_add_test(sc_bench_test SOURCES bench_test.cpp LIBS sc_cli_bench sc_alloc_counter)
target_compile_definitions(sc_bench_test PRIVATE SC_SENSORCLOUDS_EXE="$<TARGET_FILE:sensorclouds>"
                           SC_PEERS_REQUIRED=$<BOOL:${SC_REQUIRE_PEERS}>)
add_dependencies(sc_bench_test sensorclouds)
