// The commands through the binary: exit codes, messages, help.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>

#include "app_test_util.hpp"

namespace {

struct Result {
  int code = -1;
  std::string output;  // stdout and stderr
};

Result run(const std::string& args) {
  const std::string cmd = std::string(SC_SENSORCLOUDS_EXE) + " " + args + " 2>&1";
  Result r;
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) r.output.append(buf, n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

TEST(Cli, ABadConfigExitsTwoWithFileLineAndKey) {
  sc::app::test::TempDir tmp;
  const std::string text =
      "devices:\n  - name: cam\n    source: {sim: rgbd}\n    inserters: [rgdb]\n";
  const std::filesystem::path file = tmp.path() / "bad.yaml";
  std::ofstream(file) << text;
  const Result r = run("run " + file.string() + " --duration 1");
  EXPECT_EQ(r.code, 2) << r.output;
  // The simulated RGB-D camera keeps its own name, so "cam" on line 2 is at fault.
  EXPECT_NE(r.output.find(file.string() + ":2:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("devices[0].name"), std::string::npos) << r.output;
  const Result d = run("describe " + file.string());
  EXPECT_EQ(d.code, 2) << d.output;
}

TEST(Cli, AnUnknownInserterNamesItsLine) {
  sc::app::test::TempDir tmp;
  const std::string text = "devices:\n  - source: {sim: rgbd}\n    inserters: [rgdb]\n";
  const std::filesystem::path file = tmp.path() / "bad.yaml";
  std::ofstream(file) << text;
  const Result r = run("describe " + file.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(file.string() + ":3:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("unknown inserter 'rgdb'"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find('\n'), r.output.size() - 1) << "one line: " << r.output;
}

TEST(Cli, DescribeNamesTheStagesOfTheShippedCell) {
  const Result r = run(std::string("describe ") + SC_SOURCE_DIR + "/configs/cell.yaml");
  EXPECT_EQ(r.code, 0) << r.output;
  for (const char* s : {"thermal/thermal_projection", "mean(x,y,z)", "human  u8  frame"})
    EXPECT_NE(r.output.find(s), std::string::npos) << s;
}

TEST(Cli, HelpShowsExamples) {
  for (const char* cmd : {"demo", "run", "replay", "describe"}) {
    const Result r = run(std::string(cmd) + " --help");
    EXPECT_EQ(r.code, 0) << cmd;
    EXPECT_NE(r.output.find("Example"), std::string::npos) << cmd << ": " << r.output;
  }
}

TEST(Cli, RecordThenReplayAndEvents) {
  sc::app::test::TempDir tmp;
  const std::string log = (tmp.path() / "log").string();
  const std::string events = (tmp.path() / "ev.jsonl").string();
  const Result rec = run("run " + std::string(SC_SOURCE_DIR) +
                         "/configs/cell.yaml --as-fast-as-possible --cycles 6 --record " + log +
                         " --events " + events);
  ASSERT_EQ(rec.code, 0) << rec.output;
  std::ifstream in(events);
  std::size_t lines = 0;
  for (std::string line; std::getline(in, line); ++lines) {
    EXPECT_TRUE(line.starts_with("{\"cycle\":")) << line;
    EXPECT_NE(line.find("\"human\":"), std::string::npos) << line;
    EXPECT_NE(line.find("\"rgbd\":{\"frames\":1"), std::string::npos) << line;
  }
  EXPECT_EQ(lines, 6u);
  const Result rep = run("replay " + log + " --fast");
  EXPECT_EQ(rep.code, 0) << rep.output;
  EXPECT_NE(rep.output.find("replay 6/6 cycles"), std::string::npos) << rep.output;
}

// The monitor's commands: scan writes a world, monitor reads it and writes one JSON line per
// change of state; a world for another grid exits 2 naming the file.
TEST(Cli, ScanThenMonitorWritesStateChanges) {
  sc::app::test::TempDir tmp;
  const std::string config = std::string(SC_SOURCE_DIR) + "/configs/monitor.yaml";
  const std::string world = (tmp.path() / "cell.scw").string();
  const Result scan = run("scan " + config + " --out " + world + " --until 2");
  ASSERT_EQ(scan.code, 0) << scan.output;
  EXPECT_NE(scan.output.find("static world: "), std::string::npos) << scan.output;
  const std::string events = (tmp.path() / "ev.jsonl").string();
  const Result mon = run("monitor " + config + " --world " + world +
                         " --as-fast-as-possible --duration 1 --events " + events);
  ASSERT_EQ(mon.code, 0) << mon.output;
  std::ifstream in(events);
  std::string first;
  std::getline(in, first);
  // Starting in STOP is no change; clear for the hold time, it runs.
  EXPECT_TRUE(first.starts_with("{\"t\":0.500,\"state\":\"RUN\"")) << first;
  EXPECT_NE(mon.output.find("safety: "), std::string::npos) << mon.output;

  const std::string other = (tmp.path() / "other.yaml").string();
  std::ifstream src(config);
  std::string text((std::istreambuf_iterator<char>(src)), std::istreambuf_iterator<char>());
  text.replace(text.find("resolution: 0.025"), 17, "resolution: 0.05");
  std::ofstream(other) << text;
  const Result bad = run("monitor " + other + " --world " + world + " --duration 1");
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find(world), std::string::npos) << bad.output;
  EXPECT_EQ(bad.output.find("RUN"), std::string::npos) << bad.output;
}

}  // namespace
