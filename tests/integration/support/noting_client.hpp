#pragma once
// A joined client for tests that wait for one message while others pass by: until() hands every
// message it receives (the awaited one too) to the test's note(), which acknowledges frames with
// ack() (so the server keeps sending) and keeps what the test needs (CRTP: `struct Peer :
// NotingClient<Peer> { void note(const v1::ServerMessage&); }`).
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>

#include <gtest/gtest.h>

#include "ws_test_client.hpp"

namespace fluocast::test {

template <typename Self>
struct NotingClient : JoinedClient {
  std::uint64_t seq = 10;

  std::optional<fluocast::v1::ServerMessage> until(const std::function<bool(const fluocast::v1::ServerMessage&)>& match,
                                                   std::chrono::milliseconds timeout = std::chrono::seconds(120)) {
    Self& self = static_cast<Self&>(*this);
    auto m = client->receive_until(match, timeout, [&self](const fluocast::v1::ServerMessage& skipped) { self.note(skipped); });
    if (m) self.note(*m);
    return m;
  }
  // The SceneState that brings the dataset to `channels` channels (a new derived channel), or
  // nothing after a test failure (an Error or a timeout).
  std::optional<fluocast::v1::DatasetInfo> grown_to(int channels) {
    auto m = until([&](const fluocast::v1::ServerMessage& msg) {
      return msg.has_error() || (msg.has_scene_state() && msg.scene_state().has_dataset() &&
                                 msg.scene_state().dataset().channels_size() >= channels);
    });
    if (!m || m->has_error()) {
      ADD_FAILURE() << (m ? m->DebugString() : "timeout");
      return std::nullopt;
    }
    return m->scene_state().dataset();
  }
  void ack(const fluocast::v1::ServerMessage& m) {
    if (m.has_frame()) client->send(make_frame_ack(++seq, m.frame()));
  }
};

}  // namespace fluocast::test
