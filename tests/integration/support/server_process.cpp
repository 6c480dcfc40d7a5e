#include "server_process.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <regex>
#include <thread>

extern char** environ;

namespace fluocast::test {

core::Result<std::unique_ptr<ServerProcess>> ServerProcess::start(const std::string& binary,
                                                                 const std::vector<std::string>& args,
                                                                 std::chrono::seconds timeout) {
  int pipe_fds[2];
  if (::pipe(pipe_fds) != 0) return core::make_error(core::ErrorCode::kIo, "pipe failed");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&actions, pipe_fds[0]);
  std::vector<std::string> storage;
  storage.push_back(binary);
  storage.insert(storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& s : storage) argv.push_back(s.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, binary.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(pipe_fds[1]);
  if (rc != 0) {
    ::close(pipe_fds[0]);
    return core::make_error(core::ErrorCode::kIo, "cannot start " + binary);
  }
  // Read stdout until the listening line (or exit / timeout).
  const std::regex listening(R"(fluocast listening on (https?://([0-9.]+|\[[0-9a-f:]+\]):([0-9]+)))");
  std::string out;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::smatch match;
  bool found = false;
  while (!found && std::chrono::steady_clock::now() < deadline) {
    pollfd pfd{pipe_fds[0], POLLIN, 0};
    if (::poll(&pfd, 1, 100) > 0) {
      char buffer[512];
      const ssize_t n = ::read(pipe_fds[0], buffer, sizeof buffer);
      if (n <= 0) break;  // the server closed stdout: it exited
      out.append(buffer, static_cast<std::size_t>(n));
      found = std::regex_search(out, match, listening);
    }
  }
  ::close(pipe_fds[0]);  // later stdout writes would get EPIPE; the server prints nothing more there
  if (!found) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    return core::make_error(core::ErrorCode::kIo, "server did not report listening; stdout: " + out);
  }
  const auto port = static_cast<std::uint16_t>(std::stoi(match[3].str()));
  return std::unique_ptr<ServerProcess>(new ServerProcess(pid, match[1].str(), port));
}

bool ServerProcess::running() {
  if (stopped_) return false;
  int status = 0;
  const pid_t r = ::waitpid(pid_, &status, WNOHANG);
  if (r == pid_) {
    stopped_ = true;
    status_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return false;
  }
  return true;
}

int ServerProcess::stop() {
  if (stopped_) return status_;
  ::kill(pid_, SIGTERM);
  for (int i = 0; i < 200; ++i) {
    if (!running()) return status_;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ::kill(pid_, SIGKILL);
  ::waitpid(pid_, nullptr, 0);
  stopped_ = true;
  return -1;
}

void ServerProcess::kill_hard() {
  if (stopped_) return;
  ::kill(pid_, SIGKILL);
  ::waitpid(pid_, nullptr, 0);
  stopped_ = true;
  status_ = -1;
}

ServerProcess::~ServerProcess() { stop(); }

}  // namespace fluocast::test
