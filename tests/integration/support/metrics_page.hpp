#pragma once
// The server's GET /metrics page (Prometheus text) as name → value, for the budget checks of the
// integration tests. Series with labels (`name{...} value`) and comments are left out.
#include <cstdint>
#include <map>
#include <string>

#include "core/result.hpp"

namespace fluocast::test {

std::map<std::string, double> parse_metrics(const std::string& body);

// GET /metrics of the server on 127.0.0.1:`port`; an error unless it answers 200.
core::Result<std::map<std::string, double>> get_metrics(std::uint16_t port);

}  // namespace fluocast::test
