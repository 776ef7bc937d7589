#!/usr/bin/env bash
# The whole test suite: install, build, run every test through CTest, then the real-time core's
# and the file readers' tests again under AddressSanitizer and UndefinedBehaviorSanitizer, and
# the frame hand-off between threads and the thread pool under ThreadSanitizer.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh --tests
scripts/build.sh
ctest --test-dir build --output-on-failure --parallel "$(nproc)"

# The sanitizer builds compile at -O1 (what AddressSanitizer recommends): Boost.Beast's templates
# take twice as long at -O2, and CI's two cores are the limit.
san_flags=(-DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g -DNDEBUG"
  "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g -DNDEBUG")
sanitized=(sc_aggregator_reference_test sc_build_errors_test sc_model_memory_test sc_io_test
  sc_io_ply_test sc_io_depth_images_test sc_io_frame_log_test sc_voxelize_test sc_inserters_test
  sc_ray_lanes_test sc_block_store_test sc_projection_visibility_test sc_robot_test sc_safety_test
  sc_io_world_file_test sc_view_server_test sc_ros2_messages_test sc_io_mcap_test)
cmake -S . -B build-asan -G Ninja "${san_flags[@]}" -DSC_SANITIZE=address,undefined \
  -DSC_NATIVE=OFF -DSC_BUILD_BENCH=OFF >/dev/null
cmake --build build-asan --parallel "$(nproc)" --target "${sanitized[@]}"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
for t in "${sanitized[@]}"; do
  echo "== $t (address, undefined)"
  build-asan/bin/"$t" --gtest_brief=1
done

# The core's vector paths (AVX-512 where this CPU has it) under the same sanitizers: the build
# above is portable (SC_NATIVE=OFF), so its SIMD-against-scalar tests compare scalar paths.
native=(sc_ray_lanes_test sc_block_store_test sc_projection_visibility_test)
cmake -S . -B build-asan-native -G Ninja "${san_flags[@]}" \
  -DSC_SANITIZE=address,undefined -DSC_NATIVE=ON -DSC_BUILD_BENCH=OFF >/dev/null
cmake --build build-asan-native --parallel "$(nproc)" --target "${native[@]}"
for t in "${native[@]}"; do
  echo "== $t (address, undefined, native)"
  build-asan-native/bin/"$t" --gtest_brief=1
done

cmake -S . -B build-tsan -G Ninja "${san_flags[@]}" -DSC_SANITIZE=thread \
  -DSC_NATIVE=OFF -DSC_BUILD_BENCH=OFF >/dev/null
cmake --build build-tsan --parallel "$(nproc)" --target sc_frame_buffer_test sc_executor_test
for t in sc_frame_buffer_test sc_executor_test; do
  echo "== $t (thread)"
  TSAN_OPTIONS=halt_on_error=1 build-tsan/bin/"$t" --gtest_brief=1
done
