// Polls a condition until it holds or the time is up, for the viewer's tests of threads and
// sockets (it never asserts on the time taken).
#pragma once

#include <chrono>
#include <functional>
#include <thread>

namespace sc::view::test {

inline bool eventually(const std::function<bool()>& done, double seconds = 20.0) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < until) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return done();
}

}  // namespace sc::view::test
