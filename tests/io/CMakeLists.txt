find_package(fmt REQUIRED)
sc_add_test(sc_io_test SOURCES pcd_test.cpp LIBS sc_io)
sc_add_test(sc_io_ply_test SOURCES ply_test.cpp LIBS sc_io)
# The depth image test writes TIFF variants (tiles, big-endian, codecs) with libtiff itself.
find_package(TIFF REQUIRED)
sc_add_test(sc_io_depth_images_test SOURCES depth_images_test.cpp LIBS sc_io TIFF::TIFF)
sc_add_test(sc_io_frame_log_test SOURCES frame_log_test.cpp LIBS sc_io)
sc_add_test(sc_io_world_file_test SOURCES world_file_test.cpp LIBS sc_io)
sc_add_test(sc_io_mcap_test SOURCES mcap_test.cpp LIBS sc_io fmt::fmt)
