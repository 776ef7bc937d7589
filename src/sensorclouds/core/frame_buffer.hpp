// How frames travel from a device's producer thread to the pipeline: frames that own their
// columns, and a latest-value (triple) buffer between one producer and one consumer.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "sensorclouds/core/frame.hpp"

namespace sc {

/// A frame that owns its columns. Reshaping to a layout it had before reuses its memory, so a
/// producer filling frames of one size allocates only for the first few.
class OwnedFrame {
 public:
  double stamp_s = 0.0;
  std::uint64_t sequence = 0;
  std::uint32_t width = 0;
  std::uint32_t height = 0;

  /// Sets the columns and the point count; keeps the data of columns already there.
  void reshape(std::span<const FieldDecl> fields, std::size_t count);
  std::size_t count() const { return count_; }
  std::size_t column_count() const { return names_.size(); }

  /// A column's bytes (count * size_of(type)), or null when there is no such column.
  std::byte* data(std::string_view name);
  const std::byte* data(std::string_view name) const;
  template <class T>
  T* column(std::string_view name) {
    return reinterpret_cast<T*>(data(name));
  }

  /// Copies a frame view in (reshaping to its columns).
  void assign(const PointFrame& frame);
  /// A view of this frame, valid while it is not reshaped.
  PointFrame view() const;

 private:
  std::size_t count_ = 0;
  std::vector<std::string> names_;
  std::vector<FieldType> types_;
  std::vector<std::vector<std::byte>> data_;
  std::vector<FrameColumn> columns_;
};

/// One producer, one consumer. The producer fills back() and publish()es it, never waiting;
/// take() hands the consumer the newest published frame, each at most once. A taken frame stays
/// valid and unchanged until the next take() that returns a frame.
class LatestFrame {
 public:
  OwnedFrame& back() { return frames_[back_]; }
  /// Makes back() the newest frame; a newer one replaces a frame not taken yet.
  void publish();
  /// The newest frame not taken before, or null.
  const OwnedFrame* take();
  /// Sizes all three frames for `count` points of these fields, so that a producer publishing
  /// frames up to that size never allocates.
  void reserve(std::span<const FieldDecl> fields, std::size_t count) {
    for (OwnedFrame& f : frames_) {
      const std::size_t keep = f.count();
      f.reshape(fields, count);
      f.reshape(fields, keep);
    }
  }
  /// The frame the last successful take() returned, or null before the first.
  const OwnedFrame* current() const { return taken_ ? &frames_[front_] : nullptr; }
  /// How many take()s returned a frame (a frame published twice is taken twice).
  std::uint64_t takes() const { return takes_; }

 private:
  static constexpr std::uint8_t kFresh = 4;
  std::array<OwnedFrame, 3> frames_;
  std::uint8_t back_ = 0;                // producer's
  std::atomic<std::uint8_t> middle_{1};  // index | kFresh
  std::uint8_t front_ = 2;               // consumer's
  bool taken_ = false;
  std::uint64_t takes_ = 0;
};

}  // namespace sc
