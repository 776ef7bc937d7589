#include "sensorclouds/core/frame_buffer.hpp"

#include <algorithm>
#include <cstring>

namespace sc {

void OwnedFrame::reshape(std::span<const FieldDecl> fields, std::size_t count) {
  bool same = fields.size() == names_.size();
  for (std::size_t i = 0; same && i < fields.size(); ++i)
    same = fields[i].name == names_[i] && fields[i].type == types_[i];
  if (!same) {
    names_.resize(fields.size());
    types_.resize(fields.size());
    data_.resize(fields.size());
    for (std::size_t i = 0; i < fields.size(); ++i) {
      names_[i] = fields[i].name;
      types_[i] = fields[i].type;
    }
  }
  for (std::size_t i = 0; i < fields.size(); ++i) data_[i].resize(count * size_of(types_[i]));
  count_ = count;
  columns_.resize(names_.size());
  for (std::size_t i = 0; i < names_.size(); ++i)
    columns_[i] = FrameColumn{names_[i], types_[i], data_[i].data()};
}

std::byte* OwnedFrame::data(std::string_view name) {
  for (std::size_t i = 0; i < names_.size(); ++i)
    if (names_[i] == name) return data_[i].data();
  return nullptr;
}

const std::byte* OwnedFrame::data(std::string_view name) const {
  for (std::size_t i = 0; i < names_.size(); ++i)
    if (names_[i] == name) return data_[i].data();
  return nullptr;
}

void OwnedFrame::assign(const PointFrame& frame) {
  // A small fixed list, so that assigning a frame of a known layout allocates nothing.
  std::array<FieldDecl, 16> local;
  std::vector<FieldDecl> many;
  std::span<const FieldDecl> fields;
  if (frame.columns.size() <= local.size()) {
    for (std::size_t i = 0; i < frame.columns.size(); ++i) {
      local[i].name.assign(frame.columns[i].name);
      local[i].type = frame.columns[i].type;
    }
    fields = {local.data(), frame.columns.size()};
  } else {
    for (const FrameColumn& c : frame.columns) many.push_back({std::string(c.name), c.type});
    fields = many;
  }
  reshape(fields, frame.count);
  for (std::size_t i = 0; i < frame.columns.size(); ++i) {
    if (frame.count > 0 && frame.columns[i].data != nullptr)
      std::memcpy(data_[i].data(), frame.columns[i].data, data_[i].size());
  }
  stamp_s = frame.stamp_s;
  sequence = frame.sequence;
  width = frame.width;
  height = frame.height;
}

PointFrame OwnedFrame::view() const {
  PointFrame f;
  f.stamp_s = stamp_s;
  f.sequence = sequence;
  f.count = count_;
  f.columns = columns_;
  f.width = width;
  f.height = height;
  return f;
}

void LatestFrame::publish() {
  const std::uint8_t old =
      middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
  back_ = old & 3;
}

const OwnedFrame* LatestFrame::take() {
  if ((middle_.load(std::memory_order_acquire) & kFresh) == 0) return nullptr;
  const std::uint8_t old = middle_.exchange(front_, std::memory_order_acq_rel);
  front_ = old & 3;
  taken_ = true;
  ++takes_;
  return &frames_[front_];
}

}  // namespace sc
