#include "sensorclouds/app/ros2_bridge.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "sensorclouds/ros2/cdr.hpp"

namespace sc::app {

std::string_view name_of(TopicMessage m) {
  switch (m) {
    case TopicMessage::point_cloud2:
      return "sensor_msgs/msg/PointCloud2";
    case TopicMessage::laser_scan:
      return "sensor_msgs/msg/LaserScan";
    case TopicMessage::image:
      return "sensor_msgs/msg/Image";
  }
  return "?";
}

TopicMessage default_message(FrameKind kind) {
  switch (kind) {
    case FrameKind::points:
      return TopicMessage::point_cloud2;
    case FrameKind::laser_scan:
      return TopicMessage::laser_scan;
    case FrameKind::depth_image:
    case FrameKind::image:
      return TopicMessage::image;
  }
  return TopicMessage::point_cloud2;
}

std::string camera_info_topic(std::string_view image_topic) {
  const std::size_t slash = image_topic.rfind('/');
  const std::string_view dir =
      slash == std::string_view::npos ? std::string_view() : image_topic.substr(0, slash + 1);
  return fmt::format("{}camera_info", dir);
}

namespace {

// The device's first f32 field (an image's value).
const FieldDecl* image_field(const Device& d) {
  for (const FieldDecl& f : d.fields()) {
    if (f.type == FieldType::f32) return &f;
  }
  return nullptr;
}

// Fills the columns the device declares and the message did not carry: NaN (floats), 0.
void fill_missing(const Device& device, OwnedFrame& f, std::span<const FieldDecl> carried) {
  const std::size_t n = f.count();
  // Keep what was converted: reshape keeps the data of columns already there.
  f.reshape(device.fields(), n);
  for (const FieldDecl& d : device.fields()) {
    bool have = false;
    for (const FieldDecl& c : carried) have = have || c.name == d.name;
    if (have) continue;
    std::byte* p = f.data(d.name);
    if (d.type == FieldType::f32 || d.type == FieldType::vec3f) {
      auto* v = reinterpret_cast<float*>(p);
      const std::size_t k = n * (d.type == FieldType::vec3f ? 3 : 1);
      std::fill(v, v + k, std::numeric_limits<float>::quiet_NaN());
    } else if (d.type == FieldType::f64) {
      auto* v = reinterpret_cast<double*>(p);
      std::fill(v, v + n, std::numeric_limits<double>::quiet_NaN());
    } else {
      std::memset(p, 0, n * size_of(d.type));
    }
  }
}

// A dropped message's reason on stderr: the first, then every hundredth (a broken publisher
// does not flood the log).
void log_dropped(std::string_view where, std::uint64_t dropped, std::string_view why) {
  if (dropped == 1 || dropped % 100 == 0)
    fmt::print(stderr, "ros2: {}: message dropped ({} so far): {}\n", where, dropped, why);
}

}  // namespace

TopicSource::TopicSource(std::shared_ptr<ros2::Participant> participant, Device& device,
                         TopicSourceOptions options)
    : participant_(std::move(participant)), device_(device), options_(std::move(options)) {
  const dds_topic_descriptor_t* type = nullptr;
  switch (options_.message) {
    case TopicMessage::point_cloud2:
      type = &ros2::MessageType<ros2::PointCloud2>::descriptor();
      break;
    case TopicMessage::laser_scan:
      if (device.kind() != FrameKind::laser_scan)
        throw std::invalid_argument(fmt::format("device '{}' takes {} frames, not laser scans",
                                                device.name(), sc::name_of(device.kind())));
      type = &ros2::MessageType<ros2::LaserScan>::descriptor();
      break;
    case TopicMessage::image:
      if (image_field(device) == nullptr)
        throw std::invalid_argument(
            fmt::format("device '{}' has no f32 field for an image's values", device.name()));
      type = &ros2::MessageType<ros2::Image>::descriptor();
      break;
  }
  reader_ =
      std::make_unique<ros2::RawReader>(*participant_, options_.topic, *type, options_.qos,
                                        [this](const void* msg, double t) { on_message(msg, t); });
}

TopicSource::~TopicSource() {
  reader_.reset();
}

std::string TopicSource::describe() const {
  return fmt::format("ROS 2 topic {} ({}, {}{})", options_.topic, name_of(options_.message),
                     options_.qos.reliable ? "reliable" : "best effort",
                     options_.rate_hz ? fmt::format(", {:g} Hz", *options_.rate_hz) : "");
}

TopicCounts TopicSource::counts() const {
  TopicCounts c{received_.load(), published_.load(), dropped_.load(), {}};
  std::lock_guard lock(error_mutex_);
  c.last_error = last_error_;
  return c;
}

void TopicSource::drop(const std::string& why) {
  const std::uint64_t n = dropped_.fetch_add(1) + 1;
  {
    std::lock_guard lock(error_mutex_);
    last_error_ = why;
  }
  log_dropped(options_.topic, n, why);
}

double convert_message(TopicMessage kind, const void* msg, const Device& device,
                       const std::optional<ros2::ImageScale>& scale, OwnedFrame& f) {
  const ros2::Header* header = nullptr;
  switch (kind) {
    case TopicMessage::point_cloud2: {
      const auto& cloud = *static_cast<const ros2::PointCloud2*>(msg);
      header = &cloud.header;
      const ros2::CloudLayout layout = ros2::check_layout(cloud);
      std::vector<FieldDecl> carried;
      for (const FieldDecl& d : device.fields()) {
        if (layout.find(d.name) != nullptr) carried.push_back(d);
      }
      if (carried.empty())
        throw ros2::MessageError(
            fmt::format("PointCloud2 with none of device '{}''s fields", device.name()));
      ros2::to_frame(cloud, layout, carried, f);
      if (device.kind() != FrameKind::points && f.width * f.height != f.count()) f.height = 1;
      fill_missing(device, f, carried);
      break;
    }
    case TopicMessage::laser_scan: {
      const auto& scan = *static_cast<const ros2::LaserScan*>(msg);
      header = &scan.header;
      if (device.laser() && scan.ranges._length != device.laser()->beams)
        throw ros2::MessageError(fmt::format("LaserScan with {} ranges; device '{}' has {} beams",
                                             scan.ranges._length, device.name(),
                                             device.laser()->beams));
      ros2::to_frame(scan, f);
      const FieldDecl carried[] = {{"range", FieldType::f32}};
      fill_missing(device, f, carried);
      break;
    }
    case TopicMessage::image: {
      const auto& image = *static_cast<const ros2::Image*>(msg);
      header = &image.header;
      const FieldDecl* field = image_field(device);
      if (field == nullptr)
        throw ros2::MessageError(
            fmt::format("device '{}' has no f32 field for an image's values", device.name()));
      const ros2::ImageScale s =
          scale ? *scale
          : device.kind() == FrameKind::depth_image
              ? ros2::depth_scale(image.encoding != nullptr ? image.encoding : "")
              : ros2::ImageScale{};
      if (const auto& k = device.intrinsics();
          k && (image.width != k->width || image.height != k->height))
        throw ros2::MessageError(fmt::format("Image of {} x {}; device '{}' is {} x {}",
                                             image.width, image.height, device.name(), k->width,
                                             k->height));
      ros2::to_frame(image, field->name, s, f);
      const FieldDecl carried[] = {*field};
      fill_missing(device, f, carried);
      break;
    }
  }
  return ros2::seconds(header->stamp);
}

void TopicSource::on_message(const void* msg, double source_stamp_s) {
  received_.fetch_add(1, std::memory_order_relaxed);
  OwnedFrame& f = device_.frame_to_fill();
  double stamp = 0.0;
  try {
    stamp = convert_message(options_.message, msg, device_, options_.scale, f);
  } catch (const std::exception& e) {
    drop(e.what());
    return;
  }
  if (stamp == 0.0) stamp = source_stamp_s;  // unstamped: when it was sent
  f.stamp_s = stamp - options_.epoch_s;
  f.sequence = ++sequence_;
  device_.publish();
  published_.fetch_add(1, std::memory_order_relaxed);
}

// ---- recordings ---------------------------------------------------------------------------

namespace {

// Decodes message bytes of a recording into the message type of `kind` and converts it.
struct BagDecoder {
  ros2::Owned<ros2::PointCloud2> cloud;
  ros2::Owned<ros2::LaserScan> scan;
  ros2::Owned<ros2::Image> image;
  const void* decode(TopicMessage kind, std::span<const std::byte> bytes) {
    switch (kind) {
      case TopicMessage::point_cloud2:
        cloud.decode(bytes);
        return &*cloud;
      case TopicMessage::laser_scan:
        scan.decode(bytes);
        return &*scan;
      case TopicMessage::image:
        image.decode(bytes);
        return &*image;
    }
    return nullptr;
  }
};

BagDecoder& decoder() {
  thread_local BagDecoder d;  // reused: a recording's frames decode without allocating anew
  return d;
}

}  // namespace

BagSource::BagSource(BagSourceOptions options)
    : options_(std::move(options)), bag_(std::make_unique<io::McapReader>(options_.file)) {
  const std::string where = fmt::format("{}, topic {}", options_.file.string(), options_.topic);
  const io::McapChannel* channel = bag_->channel(options_.topic);
  if (channel == nullptr) {
    std::string topics;
    for (const auto& [id, c] : bag_->channels())
      topics += fmt::format("{}{}", topics.empty() ? "" : ", ", c.topic);
    throw std::invalid_argument(fmt::format("{}: no such topic (the recording has {})", where,
                                            topics.empty() ? "none" : topics));
  }
  const io::McapSchema* schema = bag_->schema_of(*channel);
  const std::string type = schema != nullptr ? schema->name : std::string();
  if (type == "sensor_msgs/msg/PointCloud2") {
    message_ = TopicMessage::point_cloud2;
  } else if (type == "sensor_msgs/msg/LaserScan") {
    message_ = TopicMessage::laser_scan;
  } else if (type == "sensor_msgs/msg/Image") {
    message_ = TopicMessage::image;
  } else {
    throw std::invalid_argument(fmt::format(
        "{}: its messages are '{}'; SensorClouds reads sensor_msgs/msg/PointCloud2, LaserScan "
        "and Image",
        where, type.empty() ? "of no schema" : type));
  }
  if (channel->message_encoding != "cdr")
    throw std::invalid_argument(
        fmt::format("{}: encoded as '{}', not ROS 2's cdr", where, channel->message_encoding));
  const auto all = bag_->messages();
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (all[i].channel == channel->id) messages_.push_back(i);
  }
  // The device as the recording describes it: the first message that converts.
  std::optional<PinholeIntrinsics> k;
  if (!options_.camera_info.empty()) {
    const io::McapChannel* ci = bag_->channel(options_.camera_info);
    if (ci == nullptr)
      throw std::invalid_argument(
          fmt::format("{}: no topic {}", options_.file.string(), options_.camera_info));
    for (const io::McapMessageRef& m : all) {
      if (m.channel != ci->id) continue;
      try {
        ros2::Owned<ros2::CameraInfo> info;
        info.decode(bag_->read(m));
        k = ros2::intrinsics(*info);
        break;
      } catch (const std::exception&) {
        continue;  // the next one
      }
    }
    if (!k)
      throw std::invalid_argument(fmt::format("{}: no CameraInfo on {} gives a camera",
                                              options_.file.string(), options_.camera_info));
  }
  std::string first_error;
  for (std::size_t j = 0; j < messages_.size() && geometry_.fields.empty(); ++j) {
    try {
      const void* msg = decoder().decode(message_, bag_->read(all[messages_[j]]));
      switch (message_) {
        case TopicMessage::point_cloud2:
          geometry_.kind = FrameKind::points;
          geometry_.fields =
              ros2::check_layout(*static_cast<const ros2::PointCloud2*>(msg)).frame_fields();
          break;
        case TopicMessage::laser_scan:
          geometry_.kind = FrameKind::laser_scan;
          geometry_.laser = ros2::laser_geometry(*static_cast<const ros2::LaserScan*>(msg));
          geometry_.fields = {{"range", FieldType::f32}};
          break;
        case TopicMessage::image: {
          const auto& image = *static_cast<const ros2::Image*>(msg);
          geometry_.kind = options_.field == "depth" ? FrameKind::depth_image : FrameKind::image;
          geometry_.fields = {{options_.field, FieldType::f32}};
          geometry_.intrinsics = k;
          if (k && (k->width != image.width || k->height != image.height))
            throw std::invalid_argument(fmt::format("{}: images of {} x {}, but {} says {} x {}",
                                                    where, image.width, image.height,
                                                    options_.camera_info, k->width, k->height));
          break;
        }
      }
    } catch (const std::invalid_argument&) {
      throw;
    } catch (const std::exception& e) {
      if (first_error.empty()) first_error = e.what();
    }
  }
  if (geometry_.fields.empty())
    throw std::invalid_argument(fmt::format("{}: none of its {} messages converts{}{}", where,
                                            messages_.size(), first_error.empty() ? "" : ": ",
                                            first_error));
  if (messages_.size() >= 2) {
    // In nanoseconds: seconds since 1970 in a double keep only a few hundred nanoseconds.
    std::vector<std::int64_t> gaps;
    const auto ns = [&](std::size_t j) {
      return static_cast<std::int64_t>(bag_->messages()[messages_[j]].log_time_ns);
    };
    for (std::size_t j = 1; j < messages_.size(); ++j) gaps.push_back(ns(j) - ns(j - 1));
    std::nth_element(gaps.begin(), gaps.begin() + static_cast<std::ptrdiff_t>(gaps.size() / 2),
                     gaps.end());
    if (gaps[gaps.size() / 2] > 0) rate_hz_ = 1e9 / static_cast<double>(gaps[gaps.size() / 2]);
  }
}

BagSource::~BagSource() = default;

double BagSource::time_of(std::size_t j) const {
  return static_cast<double>(bag_->messages()[messages_[j]].log_time_ns) * 1e-9;
}

std::string BagSource::describe() const {
  return fmt::format("ROS 2 recording {}, topic {} ({}, {} messages{}){}", options_.file.string(),
                     options_.topic, name_of(message_), messages_.size(),
                     rate_hz_ ? fmt::format(", {:.3g} Hz", *rate_hz_) : "",
                     bag_->damage().empty() ? "" : fmt::format("; {}", bag_->damage()));
}

std::optional<double> BagSource::next_time() const {
  if (next_ >= messages_.size()) return std::nullopt;
  if (!options_.loop || messages_.size() < 2) return time_of(next_);
  const double span = time_of(messages_.size() - 1) - time_of(0) + 1.0 / rate_hz_.value_or(10.0);
  return time_of(next_) + static_cast<double>(loops_) * span;
}

void BagSource::publish_next(Device& device) {
  if (next_ >= messages_.size()) return;
  // The recorded clock moved to this pass of a loop: what the frame's stamp moves by too.
  const double shift = *next_time() - time_of(next_);
  const io::McapMessageRef& ref = bag_->messages()[messages_[next_]];
  advance();
  ++counts_.received;
  OwnedFrame& f = device.frame_to_fill();
  double stamp = 0.0;
  try {
    const void* msg = decoder().decode(message_, bag_->read(ref));
    stamp = convert_message(message_, msg, device, options_.scale, f);
  } catch (const std::exception& e) {
    ++counts_.dropped;
    counts_.last_error = e.what();
    log_dropped(fmt::format("{} in {}", options_.topic, options_.file.string()), counts_.dropped,
                e.what());
    return;
  }
  f.stamp_s = (stamp != 0.0 ? stamp : static_cast<double>(ref.log_time_ns) * 1e-9) + shift;
  f.sequence = ++sequence_;
  device.publish();
  ++counts_.published;
}

void BagSource::skip_to(double t) {
  for (std::optional<double> n = next_time(); n && *n < t; n = next_time()) advance();
}

void BagSource::advance() {
  ++next_;
  if (next_ == messages_.size() && options_.loop) {
    next_ = 0;
    ++loops_;
  }
}

TopicCounts BagSource::counts() const {
  return counts_;
}

// ---- publishing ---------------------------------------------------------------------------

struct FramePublisher::Impl {
  Impl(const Device& d, double epoch) : device(d), epoch_s(epoch), frame_id(d.name()) {}
  const Device& device;
  double epoch_s;
  std::string frame_id;
  std::unique_ptr<ros2::Writer<ros2::PointCloud2>> cloud;
  std::unique_ptr<ros2::Writer<ros2::LaserScan>> scan;
  std::unique_ptr<ros2::Writer<ros2::Image>> image;
  std::unique_ptr<ros2::Writer<ros2::CameraInfo>> info;
  ros2::CloudBuffer cloud_buffer;
  std::string encoding = "32FC1";
};

FramePublisher::FramePublisher(ros2::Participant& participant, const Device& device,
                               std::string topic, const ros2::Qos& qos, double epoch_s)
    : impl_(std::make_unique<Impl>(device, epoch_s)), message_(default_message(device.kind())) {
  switch (message_) {
    case TopicMessage::point_cloud2:
      impl_->cloud = std::make_unique<ros2::Writer<ros2::PointCloud2>>(participant, topic, qos);
      break;
    case TopicMessage::laser_scan:
      if (!device.laser())
        throw std::invalid_argument(
            fmt::format("device '{}' has no laser geometry", device.name()));
      impl_->scan = std::make_unique<ros2::Writer<ros2::LaserScan>>(participant, topic, qos);
      break;
    case TopicMessage::image: {
      if (!device.intrinsics() || image_field(device) == nullptr)
        throw std::invalid_argument(
            fmt::format("device '{}' needs intrinsics and an f32 field to be published as an image",
                        device.name()));
      impl_->image = std::make_unique<ros2::Writer<ros2::Image>>(participant, topic, qos);
      impl_->info = std::make_unique<ros2::Writer<ros2::CameraInfo>>(
          participant, camera_info_topic(topic), ros2::Qos{true, 1, true, {}, {}});
      break;
    }
  }
}

FramePublisher::~FramePublisher() = default;

std::uint32_t FramePublisher::matched() const {
  if (impl_->cloud) return impl_->cloud->matched();
  if (impl_->scan) return impl_->scan->matched();
  return impl_->image->matched();
}

void FramePublisher::publish(const PointFrame& frame) {
  Impl& m = *impl_;
  ros2::Header header{ros2::to_time(frame.stamp_s + m.epoch_s), m.frame_id.data()};
  switch (message_) {
    case TopicMessage::point_cloud2: {
      ros2::PointCloud2 cloud{};
      ros2::pack(frame.columns, frame.count, m.cloud_buffer, cloud);
      cloud.header = header;
      if (frame.height > 1 && std::size_t{frame.width} * frame.height == frame.count) {
        cloud.width = frame.width;
        cloud.height = frame.height;
        cloud.row_step = cloud.point_step * frame.width;
      }
      m.cloud->write(cloud);
      break;
    }
    case TopicMessage::laser_scan: {
      const LaserGeometry& g = *m.device.laser();
      const FrameColumn* range = frame.find("range");
      if (range == nullptr) throw std::invalid_argument("a laser frame without range");
      ros2::LaserScan scan{};
      scan.header = header;
      scan.angle_min = static_cast<float>(g.angle_min_rad);
      scan.angle_increment = static_cast<float>(g.angle_increment_rad);
      scan.angle_max = static_cast<float>(
          g.angle_min_rad + g.angle_increment_rad * (static_cast<double>(frame.count) - 1));
      scan.range_min = static_cast<float>(g.range_min_m);
      scan.range_max = static_cast<float>(g.range_max_m);
      scan.ranges = ros2::borrow<dds_sequence_float>(
          std::span(static_cast<const float*>(range->data), frame.count));
      m.scan->write(scan);
      break;
    }
    case TopicMessage::image: {
      const FieldDecl& field = *image_field(m.device);
      const FrameColumn* values = frame.find(field.name);
      if (values == nullptr || values->type != FieldType::f32)
        throw std::invalid_argument(fmt::format("an image frame without {}", field.name));
      const PinholeIntrinsics& k = *m.device.intrinsics();
      ros2::Image image{};
      image.header = header;
      image.height = frame.height;
      image.width = frame.width;
      image.encoding = m.encoding.data();
      image.is_bigendian = std::endian::native == std::endian::big;
      image.step = frame.width * 4;
      image.data = ros2::borrow<dds_sequence_uint8>(
          std::span(static_cast<const std::uint8_t*>(values->data), frame.count * sizeof(float)));
      ros2::CameraInfo info{};
      info.header = header;
      info.width = k.width;
      info.height = k.height;
      static char kModel[] = "plumb_bob";
      info.distortion_model = kModel;
      info.k[0] = k.fx, info.k[2] = k.cx, info.k[4] = k.fy, info.k[5] = k.cy, info.k[8] = 1.0;
      info.r[0] = info.r[4] = info.r[8] = 1.0;
      info.p[0] = k.fx, info.p[2] = k.cx, info.p[5] = k.fy, info.p[6] = k.cy, info.p[10] = 1.0;
      m.info->write(info);
      m.image->write(image);
      break;
    }
  }
}

// ---- robot commands ----------------------------------------------------------------------

CommandRelay::CommandRelay(robot::RobotConnection& inner, ros2::Participant& participant,
                           std::string topic, double epoch_s)
    : inner_(inner),
      epoch_s_(epoch_s),
      writer_(participant, topic, ros2::Qos{true, 64, true, {}, {}}),
      thread_([this] { loop(); }) {}

CommandRelay::~CommandRelay() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_one();
  thread_.join();
}

void CommandRelay::send(const robot::RobotCommand& command) {
  inner_.send(command);
  // Only changes travel: a command repeating the last one changes nothing in a controller.
  if (last_ && last_->kind == command.kind && last_->speed_fraction == command.speed_fraction)
    return;
  last_ = command;
  {
    std::lock_guard lock(mutex_);
    ring_[head_ % ring_.size()] = command;
    ++head_;
    if (head_ - tail_ > ring_.size()) tail_ = head_ - ring_.size();
  }
  wake_.notify_one();
}

void CommandRelay::loop() {
  std::unique_lock lock(mutex_);
  for (;;) {
    wake_.wait(lock, [&] { return stop_ || tail_ < head_; });
    while (tail_ < head_) {
      const robot::RobotCommand c = ring_[tail_ % ring_.size()];
      ++tail_;
      lock.unlock();
      static char kFrame[] = "";
      ros2::RobotCommandMsg m{{ros2::to_time(c.stamp_s + epoch_s_), kFrame},
                              static_cast<std::uint8_t>(c.kind),
                              c.speed_fraction};
      try {
        writer_.write(m);
        published_.fetch_add(1);
      } catch (const ros2::DdsError& e) {
        fmt::print(stderr, "ros2: {}\n", e.what());
      }
      lock.lock();
    }
    if (stop_) return;
  }
}

CommandFollower::CommandFollower(robot::RobotConnection& controller, ros2::Participant& participant,
                                 std::string topic, double epoch_s)
    : reader_(participant, topic, ros2::Qos{true, 64, true, {}, {}},
              [&controller, epoch_s](const ros2::RobotCommandMsg& m, double) {
                if (m.kind > static_cast<std::uint8_t>(robot::MotionCommand::resume)) return;
                controller.send({static_cast<robot::MotionCommand>(m.kind), m.speed_fraction,
                                 ros2::seconds(m.header.stamp) - epoch_s});
              }) {}

}  // namespace sc::app
