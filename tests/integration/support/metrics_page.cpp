#include "metrics_page.hpp"

#include <sstream>

#include "ws_test_client.hpp"

namespace fluocast::test {

std::map<std::string, double> parse_metrics(const std::string& body) {
  std::map<std::string, double> out;
  std::istringstream lines(body);
  for (std::string line; std::getline(lines, line);) {
    if (line.empty() || line[0] == '#' || line.find('{') != std::string::npos) continue;
    const auto space = line.find(' ');
    if (space != std::string::npos) out[line.substr(0, space)] = std::stod(line.substr(space + 1));
  }
  return out;
}

core::Result<std::map<std::string, double>> get_metrics(std::uint16_t port) {
  auto got = http_get("127.0.0.1", port, "/metrics");
  if (!got) return got.error();
  if (got->status != 200) {
    return core::make_error(core::ErrorCode::kInternal, "GET /metrics answered " + std::to_string(got->status));
  }
  return parse_metrics(got->body);
}

}  // namespace fluocast::test
