sc_add_test(sc_io_test SOURCES pcd_test.cpp LIBS sc_io)
