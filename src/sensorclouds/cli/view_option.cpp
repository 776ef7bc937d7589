#include "sensorclouds/cli/view_option.hpp"

#include <fmt/core.h>

#include "sensorclouds/view/assets.hpp"
#include "sensorclouds/view/cell_feed.hpp"
#include "sensorclouds/view/server.hpp"

namespace sc::cli {

void add_view_options(CLI::App& sub, ViewOptions& o) {
  o.option = sub.add_option("--view", o.address,
                            "serve the live viewer at HOST:PORT (default 127.0.0.1:8765): the page "
                            "over HTTP and the Foxglove WebSocket protocol on the same port, for "
                            "a browser, Foxglove or Lichtblick")
                 ->expected(0, 1)
                 ->check([](const std::string& text) {
                   try {
                     (void)view::parse_address(text);
                     return std::string();
                   } catch (const std::invalid_argument& e) {
                     return std::string(e.what());
                   }
                 });
  sub.add_option("--view-rate", o.rate_hz,
                 "viewer: state, scene and timings messages a second, at most")
      ->capture_default_str()
      ->check(CLI::Range(0.1, 60.0));
  sub.add_option("--view-cloud-rate", o.cloud_rate_hz,
                 "viewer: voxel and ROI clouds a second, at most (and at most --view-rate)")
      ->capture_default_str()
      ->check(CLI::Range(0.1, 60.0));
  sub.add_option("--view-voxels", o.max_voxels,
                 "viewer: voxels per message, at most (sampled evenly beyond)")
      ->capture_default_str()
      ->check(CLI::Range(1, 2000000));
  sub.add_option("--view-clients", o.max_clients, "viewer: connected clients, at most")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
}

LiveView::LiveView(const app::Application& a, const ViewOptions& o) {
  const auto [host, port] = view::parse_address(o.address.empty() ? "127.0.0.1:8765" : o.address);
  view::ServerOptions s;
  s.host = host;
  s.port = port;
  s.max_clients = o.max_clients;
  s.assets = view::page_assets();
  server_ = std::make_unique<view::ViewServer>(std::move(s));
  feed_ = std::make_unique<view::CellFeed>(
      a, *server_, view::FeedOptions{o.rate_hz, o.cloud_rate_hz, o.max_voxels});
  server_->start();
  feed_->start();
  const std::string shown = host.find(':') != std::string::npos ? "[" + host + "]" : host;
  fmt::print("viewer: http://{}:{}/ (Foxglove, Lichtblick: ws://{}:{})\n", shown, server_->port(),
             shown, server_->port());
  std::fflush(stdout);
}

LiveView::~LiveView() {
  const view::FeedStats f = feed_->stats();
  const view::ServerStats s = server_->stats();
  feed_.reset();
  server_.reset();
  fmt::print(
      "viewer: {} captures sent to {} clients in all ({} frames dropped for slow "
      "clients, {} clients refused, {} client messages ignored)\n",
      f.encoded, s.accepted, s.dropped, s.refused, s.ignored);
}

void LiveView::on_cycle(const app::Application& a, const app::CycleReport& r) {
  feed_->on_cycle(a, r);
}

}  // namespace sc::cli
