// The commands through the binary: exit codes, messages, help.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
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
  const Result rec =
      run("demo --as-fast-as-possible --cycles 6 --record " + log + " --events " + events);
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

}  // namespace
