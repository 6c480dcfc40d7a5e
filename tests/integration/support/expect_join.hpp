#pragma once
// join_session for GoogleTest bodies: a failed join is a test failure and an empty client.
#include <gtest/gtest.h>

#include "ws_test_client.hpp"

namespace fluocast::test {

inline JoinedClient expect_join(std::uint16_t port, const JoinRequest& request) {
  auto joined = join_session(port, request);
  EXPECT_TRUE(joined.ok()) << (joined.ok() ? std::string() : joined.error().message);
  return joined.ok() ? std::move(*joined) : JoinedClient{};
}

}  // namespace fluocast::test
