# sc_io: reading and writing point cloud files (PCD v0.7, PLY), depth image sequences, frame
# logs and MCAP recordings.
add_library(sc_io
  file_access.cpp
  pcd.cpp
  pcd_ascii.cpp
  pcd_binary.cpp
  pcd_cloud.cpp
  pcd_common.cpp
  pcd_header.cpp
  ply.cpp
  ply_ascii.cpp
  ply_binary.cpp
  ply_cloud.cpp
  ply_header.cpp
  depth_images.cpp
  depth_images_png.cpp
  depth_images_tiff.cpp
  depth_images_xml.cpp
  frame_log.cpp
  mcap.cpp
  world_file.cpp)
target_include_directories(sc_io PUBLIC ${PROJECT_SOURCE_DIR}/src)

# Debian's liblzf ships a CMake package; other systems may only have the bare library.
find_package(liblzf CONFIG QUIET)
if(TARGET liblzf::liblzf)
  set(SC_LZF_TARGET liblzf::liblzf)
else()
  find_library(SC_LZF_LIBRARY NAMES lzf REQUIRED)
  find_path(SC_LZF_INCLUDE_DIR NAMES liblzf/lzf.h REQUIRED)
  add_library(sc_lzf INTERFACE)
  target_link_libraries(sc_lzf INTERFACE ${SC_LZF_LIBRARY})
  target_include_directories(sc_lzf INTERFACE ${SC_LZF_INCLUDE_DIR})
  set(SC_LZF_TARGET sc_lzf)
endif()
find_package(TIFF REQUIRED)
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(fmt REQUIRED)
# MCAP chunks: zstd and LZ4 frames (Debian's libzstd-dev, liblz4-dev; pkg-config files).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SC_ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(SC_LZ4 REQUIRED IMPORTED_TARGET liblz4)
target_link_libraries(sc_io PUBLIC sc_core PRIVATE sc_flags ${SC_LZF_TARGET} TIFF::TIFF PNG::PNG ZLIB::ZLIB fmt::fmt
                      PkgConfig::SC_ZSTD PkgConfig::SC_LZ4)
