// `--view [HOST:PORT]` on the commands that run an application (demo, run, monitor, replay): the
// live viewer's server and feed, started before the first cycle and stopped after the last.
#pragma once

#include <CLI/CLI.hpp>
#include <cstddef>
#include <memory>
#include <string>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/cycle_report.hpp"

namespace sc::view {
class ViewServer;
class CellFeed;
}  // namespace sc::view

namespace sc::cli {

struct ViewOptions {
  std::string address;  // HOST:PORT; empty with --view given: 127.0.0.1:8765
  double rate_hz = 10.0;
  double cloud_rate_hz = 5.0;
  std::size_t max_voxels = 100000;
  std::size_t max_clients = 8;
  CLI::Option* option = nullptr;  // --view, to tell whether it was given
  bool enabled() const { return option != nullptr && option->count() > 0; }
};
void add_view_options(CLI::App& sub, ViewOptions& options);

/// The server and the feed of one run; prints where to point a browser.
class LiveView {
 public:
  LiveView(const app::Application& application, const ViewOptions& options);
  ~LiveView();  // prints what the viewer sent
  void on_cycle(const app::Application& application, const app::CycleReport& report);

 private:
  std::unique_ptr<view::ViewServer> server_;
  std::unique_ptr<view::CellFeed> feed_;
};

}  // namespace sc::cli
