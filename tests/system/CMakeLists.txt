sc_add_test(sc_cell_fusion_test SOURCES cell_fusion_test.cpp LIBS sc_app)
