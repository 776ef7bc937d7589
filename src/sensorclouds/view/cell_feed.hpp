// What the viewer shows of a running application: after a cycle, at most `rate_hz` times a
// second (the clouds at most `cloud_rate_hz`; for those preferring, for up to four cycles, one that
// took a frame of every device that gives a value colour, like the thermal camera's temperature,
// and of every device that feeds nearly every cycle), the cycle's thread copies what the channels
// need (the active voxels' centres and colour fields, up to max_voxels of them, evenly sampled
// beyond that; the monitor's state, regions and robot body; the devices' poses and health; the
// stage timings) into buffers sized when the feed is made. The copy is skipped, never waited for,
// while the feed's own thread is still encoding the last one. That thread encodes the channels
// someone subscribes to and hands them to the server.
//
//   /sensorclouds/voxels        foxglove.PointCloud  voxel centres + the colour fields
//   /sensorclouds/roi           foxglove.PointCloud  the voxels some safety sensor's deviation
//   marks /sensorclouds/static_world  foxglove.PointCloud  the monitor's static world (latched)
//   /sensorclouds/scene         foxglove.SceneUpdate regions by state, robot links, sensor frusta
//   /tf                         foxglove.FrameTransforms world -> each device
//   /sensorclouds/safety        sensorclouds.SafetyState   RUN / SLOW / STOP, reason, regions
//   /sensorclouds/timings       sensorclouds.StageTimings  the cycle's stage durations
//   /sensorclouds/health        sensorclouds.SensorHealth  per device: frames, watchdog, mask
//
// Colour fields: every f32 field but x, y, z (temperature, a mean intensity), `occupancy` (the
// probability of a log-odds field), `count` (the sum of the count aggregators' fields), `roi`
// (any safety sensor's deviation) and every other u8 field (a processor's mask, like `human`).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/cycle_report.hpp"
#include "sensorclouds/view/server.hpp"

namespace sc::view {

struct FeedOptions {
  double rate_hz = 10.0;            // captures a second, at most (the state, the scene)
  double cloud_rate_hz = 5.0;       // of those, with the voxels and the ROI
  std::size_t max_voxels = 100000;  // per voxel message (and for the static world)
};

struct FeedStats {
  std::uint64_t captures = 0;      // cycles copied for the viewer
  std::uint64_t skipped_busy = 0;  // cycles due but skipped: the last copy was being encoded
  std::uint64_t encoded = 0;       // captures encoded and published
  std::size_t last_active = 0, last_sent = 0;  // voxels of the last capture, and sent of them
};

/// The channels' text; assets.cpp has the bytes built from web/ and schemas/.
struct ChannelSchemas {
  std::string_view point_cloud, scene_update, frame_transforms;
  std::string_view safety_state, stage_timings, sensor_health;
};
ChannelSchemas channel_schemas();

class CellFeed {
 public:
  /// Adds the channels to `server` (before its start()) and publishes the static world.
  CellFeed(const app::Application& app, ViewServer& server, const FeedOptions& options = {});
  ~CellFeed();
  CellFeed(const CellFeed&) = delete;
  CellFeed& operator=(const CellFeed&) = delete;

  /// Starts the feed's thread (after the server started) and publishes the static world.
  void start();
  /// After every cycle, on the cycle's thread; returns at once.
  void on_cycle(const app::Application& app, const app::CycleReport& report);
  FeedStats stats() const;
  /// The names of the colour fields, in the voxel message's order.
  std::vector<std::string> colour_fields() const;

  struct Capture;
  struct Colour;

 private:
  void capture(const app::Application& app, const app::CycleReport& report, bool clouds);
  void encode_loop();
  void encode();

  const app::Application& app_;
  ViewServer& server_;
  FeedOptions options_;
  struct Channels {
    std::uint32_t voxels, roi, world, scene, tf, safety, timings, health;
  } ch_{};
  std::vector<Colour> colours_;
  std::vector<std::size_t> colour_devices_;  // devices whose frames give the value colours
  static constexpr int kMaxWaitCycles = 4;
  int waited_ = 0;
  std::vector<std::uint32_t> took_bits_;  // per device: whether each of the last 32 cycles took one
  std::unique_ptr<Capture> capture_;
  std::mutex mutex_;  // held by the encoder while it reads capture_; the cycle only tries it
  std::condition_variable wake_;
  bool ready_ = false, stop_ = false;
  std::thread thread_;
  std::int64_t next_due_ns_ = 0, next_cloud_ns_ = 0;
  std::atomic<std::uint64_t> captures_{0}, skipped_{0}, encoded_{0};
  std::atomic<std::size_t> last_active_{0}, last_sent_{0};
  std::vector<std::byte> data_;  // the encoder's point bytes, reused
};

}  // namespace sc::view
