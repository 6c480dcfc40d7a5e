#pragma once
// Runs the real build/bin/fluocast for a test: spawns `fluocast serve ...`, waits for the
// "fluocast listening on http://HOST:PORT" line on its stdout and stops it (SIGTERM, then SIGKILL)
// when destroyed. The server's stderr (its logs) goes to the test's stderr.
#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/result.hpp"

namespace fluocast::test {

class ServerProcess {
 public:
  static core::Result<std::unique_ptr<ServerProcess>> start(const std::string& binary, const std::vector<std::string>& args,
                                                            std::chrono::seconds timeout = std::chrono::seconds(60));
  ~ServerProcess();
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  const std::string& url() const { return url_; }
  std::uint16_t port() const { return port_; }
  pid_t pid() const { return pid_; }  // e.g. to read its CPU time from /proc
  bool running();
  // SIGTERM and wait; returns the exit status (or -1).
  int stop();
  // SIGKILL and wait: a crash, nothing gets to clean up.
  void kill_hard();

 private:
  ServerProcess(pid_t pid, std::string url, std::uint16_t port) : pid_(pid), url_(std::move(url)), port_(port) {}
  pid_t pid_;
  std::string url_;
  std::uint16_t port_;
  bool stopped_ = false;
  int status_ = -1;
};

}  // namespace fluocast::test
