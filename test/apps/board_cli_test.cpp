// `cdpr board` against `cdpr sim controller` as a user runs them: two processes and a real
// pseudo-terminal between them.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "run_program.hpp"

namespace cdpr::test {
namespace {

const std::string kConfig = std::string(CDPR_SOURCE_DIR) + "/config/sim.yaml";

// Starts the simulated board; its first stdout line is the pty path.
class SimBoard {
 public:
  SimBoard() {
    int out[2];
    if (::pipe(out) != 0) return;
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(out[1], 1);
      ::close(out[0]);
      ::execl(cdpr_exe().c_str(), "cdpr", "sim", "controller", "--config", kConfig.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    ::close(out[1]);
    FILE* f = ::fdopen(out[0], "r");
    char line[256] = {};
    if (f && std::fgets(line, sizeof line, f)) port_ = std::string(line).substr(0, std::string(line).find_first_of(" \n"));
    stdout_ = f;
  }
  ~SimBoard() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      int status = 0;
      ::waitpid(pid_, &status, 0);
    }
    if (stdout_) std::fclose(stdout_);
  }
  const std::string& port() const { return port_; }

 private:
  pid_t pid_ = -1;
  std::string port_;
  FILE* stdout_ = nullptr;
};

std::string board(const SimBoard& b, const std::string& args) {
  return cdpr_exe() + " board --config " + kConfig + " --port " + b.port() + " " + args;
}

TEST(BoardCli, BringUpAndACircleEndOnTheCommandedSteps) {
  SimBoard sim;
  ASSERT_EQ(sim.port().rfind("/dev/", 0), 0u) << "no pty path from cdpr sim controller: '" << sim.port() << "'";

  RunResult r = run(board(sim, "info"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["axes"].get<int>(), 4);
  EXPECT_GT(j["rx_buffer_bytes"].get<int>(), 127);

  r = run(board(sim, "settings --write"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["differences"].get<int>(), 0);

  r = run(board(sim, "run circle 470 450 50"));
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["ok"].get<bool>());
  for (int i = 0; i < 4; ++i) EXPECT_LE(std::abs(j["difference_steps"][i].get<long>()), 1);
  EXPECT_EQ(j["link"]["unmatched_acks"].get<long>(), 0);
  EXPECT_EQ(j["link"]["lines_sent"].get<long>(), j["link"]["acks_ok"].get<long>());
  EXPECT_LE(j["link"]["peak_bytes_in_flight"].get<long>(), j["link"]["rx_buffer_bytes"].get<long>());
}

TEST(BoardCli, InfeasiblePathAndBadArgumentsAreRefusedBeforeMoving) {
  SimBoard sim;
  ASSERT_FALSE(sim.port().empty());
  RunResult r = run(board(sim, "run circle 470 450 600"));
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_FALSE(r.err.empty());
  r = run(board(sim, "move abc 3"));
  EXPECT_EQ(r.exit_code, 2);
  r = run(cdpr_exe() + " board --config " + kConfig + " --port /dev/nonexistent-tty info");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
}

}  // namespace
}  // namespace cdpr::test
