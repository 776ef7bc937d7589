// The latest-value frame buffer: the newest frame, each once, never torn; run under
// ThreadSanitizer by the test command.
#include "sensorclouds/core/frame_buffer.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <thread>
#include <vector>

#include "sensorclouds/core/device.hpp"

namespace {

const std::vector<sc::FieldDecl> kFields = {{"value", sc::FieldType::u32}};

void fill(sc::OwnedFrame& f, std::uint64_t seq, std::size_t count) {
  f.reshape(kFields, count);
  f.sequence = seq;
  f.stamp_s = static_cast<double>(seq) * 0.01;
  auto* v = f.column<std::uint32_t>("value");
  for (std::size_t i = 0; i < count; ++i) v[i] = static_cast<std::uint32_t>(seq * 7 + i);
}

bool intact(const sc::OwnedFrame& f) {
  const auto* v = reinterpret_cast<const std::uint32_t*>(f.data("value"));
  for (std::size_t i = 0; i < f.count(); ++i)
    if (v[i] != static_cast<std::uint32_t>(f.sequence * 7 + i)) return false;
  return true;
}

TEST(LatestFrame, GivesNothingBeforeTheFirstFrameAndEachFrameOnce) {
  sc::LatestFrame b;
  EXPECT_EQ(b.take(), nullptr);
  EXPECT_EQ(b.current(), nullptr);
  fill(b.back(), 1, 4);
  b.publish();
  const sc::OwnedFrame* f = b.take();
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(f->sequence, 1u);
  EXPECT_EQ(b.take(), nullptr);  // not the same frame twice
  EXPECT_EQ(b.current(), f);
}

TEST(LatestFrame, AFrameNotTakenIsReplacedByANewerOne) {
  sc::LatestFrame b;
  for (std::uint64_t s = 1; s <= 5; ++s) {
    fill(b.back(), s, 8);
    b.publish();
  }
  const sc::OwnedFrame* f = b.take();
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(f->sequence, 5u);
  EXPECT_TRUE(intact(*f));
  EXPECT_EQ(b.take(), nullptr);
}

TEST(LatestFrame, ATakenFrameStaysUnchangedWhileTheProducerGoesOn) {
  sc::LatestFrame b;
  fill(b.back(), 1, 16);
  b.publish();
  const sc::OwnedFrame* f = b.take();
  for (std::uint64_t s = 2; s <= 10; ++s) {
    fill(b.back(), s, 16);
    b.publish();
  }
  EXPECT_EQ(f->sequence, 1u);
  EXPECT_TRUE(intact(*f));
  const sc::OwnedFrame* g = b.take();
  ASSERT_NE(g, nullptr);
  EXPECT_EQ(g->sequence, 10u);
}

TEST(LatestFrame, UnderConcurrencyFramesAreNewerEachTimeWholeAndTheLastOneArrives) {
  sc::LatestFrame b;
  constexpr std::uint64_t kFrames = 20000;
  std::atomic<bool> done{false}, started{false};
  std::atomic<std::uint64_t> seen{0};
  std::thread producer([&] {
    while (!started.load(std::memory_order_acquire)) std::this_thread::yield();
    for (std::uint64_t s = 1; s <= kFrames; ++s) {
      fill(b.back(), s, 64 + s % 3);
      b.publish();
      // The harness (not the buffer) paces the producer now and then, so that the two threads
      // interleave even on a busy machine.
      if (s % 100 == 0)
        while (seen.load(std::memory_order_acquire) + 100 < s) std::this_thread::yield();
    }
    done.store(true, std::memory_order_release);
  });
  std::uint64_t last = 0, taken = 0, torn = 0, repeated = 0;
  started.store(true, std::memory_order_release);
  for (;;) {
    const bool finished = done.load(std::memory_order_acquire);
    if (const sc::OwnedFrame* f = b.take()) {
      ++taken;
      repeated += f->sequence <= last;
      torn += !intact(*f);
      last = f->sequence;
      seen.store(last, std::memory_order_release);
    } else if (finished) {
      break;
    }
  }
  producer.join();
  EXPECT_EQ(repeated, 0u);
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(last, kFrames);
  EXPECT_GE(taken, kFrames / 200);  // the pacing guarantees one take per 200 frames
  std::printf("%llu of %llu frames taken, none twice, none torn\n",
              static_cast<unsigned long long>(taken), static_cast<unsigned long long>(kFrames));
}

TEST(Device, SubmitCopiesTheFrameSoTheCallersBufferMayChange) {
  sc::Device d("cam", kFields);
  std::vector<std::uint32_t> v = {1, 2, 3};
  const std::array<sc::FrameColumn, 1> cols = {
      sc::FrameColumn{"value", sc::FieldType::u32, v.data()}};
  d.submit({0.5, 9, v.size(), cols});
  v = {7, 7, 7};
  const auto f = d.take();
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->sequence, 9u);
  EXPECT_DOUBLE_EQ(f->stamp_s, 0.5);
  const auto* got = static_cast<const std::uint32_t*>(f->find("value")->data);
  EXPECT_EQ(got[0], 1u);
  EXPECT_EQ(got[2], 3u);
  EXPECT_FALSE(d.take().has_value());
}

TEST(Device, AMovingMountGivesThePoseAtTheFramesTimestamp) {
  sc::Device d("wrist", sc::xyz_fields());
  EXPECT_FALSE(d.moving());
  d.set_pose_source([](double t) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(t, 0.0, 0.0);
    return T;
  });
  EXPECT_TRUE(d.moving());
  EXPECT_DOUBLE_EQ(d.pose_at(2.5).translation().x(), 2.5);
}

}  // namespace
