// sensorclouds replay DIR: a recording (run/demo --record DIR) again, cycle by cycle with the
// frames each cycle took, so the model comes out bit for bit the same.
#include "sensorclouds/cli/commands.hpp"
#include "sensorclouds/cli/status_line.hpp"

namespace sc::cli {

Command add_replay(CLI::App& app) {
  struct Options {
    std::string dir, events;
    bool fast = false;
    ViewOptions view;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "replay", "Replay a recording (made with --record) at the recorded pace, or --fast");
  sub->add_option("dir", o->dir, "recording folder")->required();
  sub->add_flag("--fast", o->fast, "as fast as possible");
  sub->add_option("--events", o->events, "write one JSON line per cycle to this file");
  add_view_options(*sub, o->view);
  sub->footer(
      "Example:\n  sensorclouds demo --duration 5 --record cell_log\n"
      "  sensorclouds replay cell_log --fast --events replay.jsonl\n"
      "  sensorclouds replay cell_log --view   # and open http://127.0.0.1:8765/");
  return [o] { return replay_live(o->dir, o->fast, o->events, o->view); };
}

}  // namespace sc::cli
