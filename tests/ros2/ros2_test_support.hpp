// What the ROS 2 tests share: a DDS domain of the test process's own (so that tests running in
// parallel do not meet), waiting for something to happen, and reading a file's bytes.
#pragma once

#include <unistd.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <thread>
#include <vector>

namespace sc::test {

inline std::uint32_t test_domain() {
  return 1 + static_cast<std::uint32_t>(getpid()) % 200;
}

/// Polls `done` every 10 ms for up to 5 s; its last answer.
template <class F>
bool eventually(F&& done) {
  for (int i = 0; i < 500; ++i) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return done();
}

inline std::vector<std::byte> read_file_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::vector<char> c((std::istreambuf_iterator<char>(in)), {});
  std::vector<std::byte> b(c.size());
  if (!c.empty()) std::memcpy(b.data(), c.data(), c.size());
  return b;
}

}  // namespace sc::test
