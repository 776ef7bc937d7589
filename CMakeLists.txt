cmake_minimum_required(VERSION 3.22)
# C is enabled because Debian's PCL config needs it.
project(SensorClouds VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# The README's commands build on the machine that runs the cell: our code is compiled for its
# CPU (the block lookups and the finalize passes vectorise with its gathers). Set OFF for a
# binary that runs on any x86-64.
option(SC_NATIVE "Compile our own code with -march=native (never the PCL-facing benchmarks)" ON)
option(SC_BUILD_TESTS "Build the tests" ON)
option(SC_BUILD_BENCH "Build the benchmarks" ON)
# The tests and the bench compare us with PCL and OctoMap; where the tests are built, a missing
# peer fails the configure instead of leaving its comparisons out. OFF leaves them out (with a
# warning), e.g. to build the library on a machine without them.
if(SC_BUILD_TESTS)
  set(sc_peers_default ON)
else()
  set(sc_peers_default OFF)
endif()
option(SC_REQUIRE_PEERS "Fail the configure when PCL or OctoMap is missing" ${sc_peers_default})
set(SC_SANITIZE "" CACHE STRING "Sanitizers for our code, e.g. address,undefined or thread; empty for none")

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
# oneTBB: its allocators are counted by the allocation counter (src/sensorclouds/cli/alloc_counter.*).
find_package(TBB REQUIRED)

# Flags for our own targets: warnings are errors, nothing leaks to users of the targets.
add_library(sc_flags INTERFACE)
target_compile_options(sc_flags INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Werror
  # floor() and float->int conversions vectorise only without trapping maths.
  -fno-trapping-math
  # No fused multiply-adds unless written: a model comes out bit for bit the same whether or not
  # the build targets a CPU that has them (SC_NATIVE), and voxel indices match the peers'.
  -ffp-contract=off)
if(SC_NATIVE)
  target_compile_options(sc_flags INTERFACE -march=native)
  # GCC 12's own AVX-512 headers trip its uninitialised-value warnings where Eigen reduces a
  # vector (GCC bug 105593, fixed in 13); the portable build (SC_NATIVE=OFF) still checks them.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(sc_flags INTERFACE -Wno-uninitialized -Wno-maybe-uninitialized)
  endif()
endif()
if(SC_SANITIZE)
  target_compile_options(sc_flags INTERFACE -fsanitize=${SC_SANITIZE} -fno-omit-frame-pointer)
  target_link_options(sc_flags INTERFACE -fsanitize=${SC_SANITIZE})
endif()

# Compiles a text file into the build: `template` (a .cpp.in naming @var@) becomes `output`
# with the file's text as `var`; editing the file reconfigures.
function(sc_embed_text file var template output)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${file})
  file(READ ${file} ${var})
  configure_file(${template} ${output} @ONLY)
endfunction()

add_subdirectory(src/sensorclouds)
add_subdirectory(peers)
add_subdirectory(examples)

if(SC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SC_BUILD_BENCH)
  add_subdirectory(bench)
endif()
