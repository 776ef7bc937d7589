// One application split over processes on loopback, as `sensorclouds node` runs it: the
// simulated cell's three sensors each in a node of its own, publishing ROS 2 messages, and the
// monitor node fed from their topics. The monitor reaches RUN once the person has left (so the
// frames arrived, on time and whole enough for the model to agree with the static world, and
// the sensors' simulated arm followed the monitor's commands); then the laser's node is killed
// and the watchdog stops the arm for that sensor at the first cycle its newest frame is older
// than its limit (two of its periods).
#include <fcntl.h>
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace {

using namespace std::chrono_literals;

double now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

struct Process {
  pid_t pid = 0;
  std::filesystem::path out;
  Process(std::vector<std::string> args, std::filesystem::path log) : out(std::move(log)) {
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t files;
    posix_spawn_file_actions_init(&files);
    posix_spawn_file_actions_addopen(&files, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&files, 1, 2);
    EXPECT_EQ(posix_spawn(&pid, SC_SENSORCLOUDS_EXE, &files, nullptr, argv.data(), environ), 0);
    posix_spawn_file_actions_destroy(&files);
  }
  ~Process() {
    if (pid > 0) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  }
  std::string text() const {
    std::ifstream in(out);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  /// Waits for the exit (up to `limit`); the exit status, or -1 after the limit.
  int wait(std::chrono::seconds limit) {
    const auto end = std::chrono::steady_clock::now() + limit;
    for (;;) {
      int status = 0;
      if (waitpid(pid, &status, WNOHANG) == pid) {
        pid = 0;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      if (std::chrono::steady_clock::now() > end) return -1;
      std::this_thread::sleep_for(50ms);
    }
  }
};

TEST(NodeSplit, SensorNodesFeedTheMonitorNodeAndAKilledNodeStopsTheArm) {
  const std::filesystem::path dir = std::filesystem::path(SC_TEST_OUT) / "node_split";
  std::filesystem::create_directories(dir);
  const std::string domain = std::to_string(1 + static_cast<unsigned>(getpid()) % 200);
  // Data time 15 s now: the person has left the arm (it walks in again at 32 s).
  const double epoch = std::floor(now_s()) - 15.0;
  const std::string e = fmt::format("{:.0f}", epoch);
  std::vector<std::unique_ptr<Process>> sensors;
  for (const char* s : {"rgbd", "laser", "thermal"}) {
    sensors.push_back(std::make_unique<Process>(
        std::vector<std::string>{"sensorclouds", "node", "sensor", "--sim", s, "--domain", domain,
                                 "--epoch", e, "--duration", "60"},
        dir / fmt::format("{}.log", s)));
  }
  const std::filesystem::path events = dir / "events.jsonl";
  Process monitor({"sensorclouds", "node", "monitor", "--domain", domain, "--epoch", e,
                   "--duration", "9", "--events", events.string()},
                  dir / "monitor.log");
  // The monitor scans the cell's world first, then monitors: the laser dies 4 s into that.
  for (int i = 0; i < 600 && monitor.text().find("2. monitoring") == std::string::npos; ++i)
    std::this_thread::sleep_for(50ms);
  ASSERT_NE(monitor.text().find("2. monitoring"), std::string::npos) << monitor.text();
  std::this_thread::sleep_for(4s);
  ASSERT_EQ(kill(sensors[1]->pid, SIGKILL), 0);
  const double killed = now_s() - epoch;
  sensors[1]->wait(5s);
  EXPECT_EQ(monitor.wait(60s), 0) << monitor.text();
  for (auto& s : sensors) {
    if (s->pid > 0) kill(s->pid, SIGTERM);
  }
  for (auto& s : sensors) {
    if (s->pid > 0) {
      EXPECT_EQ(s->wait(10s), 0) << s->text();
    }
  }
  std::ifstream in(events);
  ASSERT_TRUE(in) << events;
  const std::regex line(R"re(\{"t":([\d.]+),"state":"(\w+)","reason":"([^"]*)")re");
  const std::regex stale(R"re(sensor 'laser': newest frame ([\d.]+) s old \(limit ([\d.]+) s\))re");
  bool ran = false;
  std::optional<double> stop_t, age, limit;
  std::string l;
  std::vector<std::string> all;
  while (std::getline(in, l)) {
    all.push_back(l);
    std::smatch m;
    ASSERT_TRUE(std::regex_search(l, m, line)) << l;
    const double t = std::stod(m[1]);
    if (t < killed - 0.2 && m[2] == "RUN") ran = true;
    std::smatch s;
    const std::string reason = m[3];
    if (!stop_t && m[2] == "STOP" && std::regex_search(reason, s, stale)) {
      stop_t = t;
      age = std::stod(s[1]);
      limit = std::stod(s[2]);
    }
  }
  const std::string story = ::testing::PrintToString(all);
  EXPECT_TRUE(ran) << "no RUN before the kill at " << killed << ": " << story;
  ASSERT_TRUE(stop_t) << "no STOP for the laser's staleness: " << story;
  // The laser runs at 25 Hz: limit two periods (and the watchdog's slack); the STOP comes at
  // the first 30 Hz cycle past it, and after the kill.
  EXPECT_NEAR(*limit, 0.08, 0.005);
  EXPECT_GT(*age, *limit);
  EXPECT_LE(*age, *limit + 1.0 / 30 + 0.005) << story;
  const double last_frame = *stop_t - *age;
  EXPECT_LE(last_frame, killed + 0.005) << story;  // no frame after the kill
  fmt::print(
      "laser killed at data time {:.3f} s; its newest frame {:.3f} s; STOP at {:.3f} s: "
      "{:.0f} ms after the kill, {:.0f} ms after its newest frame (limit {:.0f} ms)\n",
      killed, last_frame, *stop_t, (*stop_t - killed) * 1e3, *age * 1e3, *limit * 1e3);
}

}  // namespace
