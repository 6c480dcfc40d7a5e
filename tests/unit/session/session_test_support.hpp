#pragma once
// Drives session::Client / Session without sockets: a recording ClientSink, an io_context pumped
// by the test, the manual FakeRenderThread and a real EncoderPool.
#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio/io_context.hpp>

#include "core/demo_dataset.hpp"
#include "fake_render_thread.hpp"
#include "fluocast/v1/fluocast.pb.h"
#include "session/client.hpp"
#include "session/session_registry.hpp"
#include "stream/encoder_pool.hpp"

namespace fluocast::test {

namespace v1 = fluocast::v1;

inline std::string flatten(const session::OutboundMessage& m) {
  std::string bytes(reinterpret_cast<const char*>(m.head.data()), m.head_size);
  for (const auto& part : m.parts) {
    if (part) bytes += *part;
  }
  return bytes;
}

class RecordingSink : public session::ClientSink {
 public:
  void send(session::OutboundMessage message) override {
    v1::ServerMessage decoded;
    const bool ok = decoded.ParseFromString(flatten(message));
    std::lock_guard lock(mutex_);
    if (!ok) ++undecodable_;
    messages_.push_back(std::move(decoded));
  }
  void close() override {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  std::vector<v1::ServerMessage> messages() const {
    std::lock_guard lock(mutex_);
    return messages_;
  }
  std::vector<v1::Frame> frames() const {
    std::vector<v1::Frame> out;
    for (const auto& m : messages()) {
      if (m.has_frame()) out.push_back(m.frame());
    }
    return out;
  }
  std::vector<v1::Error> errors() const {
    std::vector<v1::Error> out;
    for (const auto& m : messages()) {
      if (m.has_error()) out.push_back(m.error());
    }
    return out;
  }
  std::size_t count(v1::ServerMessage::MsgCase kind) const {
    std::size_t n = 0;
    for (const auto& m : messages()) n += m.msg_case() == kind ? 1 : 0;
    return n;
  }
  int undecodable() const {
    std::lock_guard lock(mutex_);
    return undecodable_;
  }

 private:
  mutable std::mutex mutex_;
  std::vector<v1::ServerMessage> messages_;
  int undecodable_ = 0;
  bool closed_ = false;
};

struct TestClient {
  explicit TestClient(session::SessionRegistry& registry)
      : sink(std::make_shared<RecordingSink>()), client(std::make_unique<session::Client>(registry, sink)) {}
  void send(v1::ClientMessage message) {
    std::string bytes;
    message.SerializeToString(&bytes);
    client->on_message(bytes);
  }
  std::shared_ptr<RecordingSink> sink;
  std::unique_ptr<session::Client> client;
};

inline session::SessionOptions quiet_options() {
  session::SessionOptions options;
  options.quality.tier_switching = false;  // every frame a still: deterministic sizes and counts
  options.default_width = 32;
  options.default_height = 24;
  return options;
}

// The 16×16×8 demo, as the dataset a test registry starts with.
inline session::SessionDataset small_demo_dataset() {
  core::DemoOptions demo;
  demo.dims = {16, 16, 8};
  session::SessionDataset dataset;
  dataset.dataset = core::make_demo_dataset(demo);
  dataset.name = "demo";
  dataset.timepoint = *dataset.dataset->timepoint(0);
  return dataset;
}

class SessionHarness {
 public:
  explicit SessionHarness(session::SessionOptions options = quiet_options(),
                          FakeRenderThread::Mode mode = FakeRenderThread::Mode::kManual)
      : renderer(mode) {
    auto pool = stream::EncoderPool::start({.threads = 1, .queue_capacity = 8});
    encoders = std::move(*pool);
    const session::SessionDataset dataset = small_demo_dataset();
    session::SessionServices services{&renderer, encoders.get(), "test"};
    session::RegistryOptions registry_options;
    registry_options.session = options;
    registry = std::make_unique<session::SessionRegistry>(io.get_executor(), services, dataset, registry_options);
  }
  ~SessionHarness() {
    registry->close_all();
    pump_for(std::chrono::milliseconds(5));
  }

  // Runs ready handlers until `done` holds or the timeout passes.
  bool pump_until(const std::function<bool()>& done, std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      io.restart();
      io.poll();
      if (done()) return true;
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    return false;
  }
  void pump_for(std::chrono::milliseconds duration) {
    pump_until([] { return false; }, duration);
  }
  // Completes the pending render jobs and waits until their frames have been encoded and handled.
  int render_and_deliver(const std::function<bool()>& delivered) {
    pump_for(std::chrono::milliseconds(2));
    const int n = renderer.complete_pending();
    pump_until(delivered);
    return n;
  }

  boost::asio::io_context io;
  FakeRenderThread renderer;
  std::unique_ptr<stream::EncoderPool> encoders;
  std::unique_ptr<session::SessionRegistry> registry;
};

inline v1::ClientMessage hello_message(std::uint64_t seq, const std::string& session_id = "",
                                       const std::string& token = "", std::uint32_t width = 0,
                                       std::uint32_t height = 0) {
  v1::ClientMessage m;
  m.set_seq(seq);
  auto* hello = m.mutable_hello();
  hello->set_session_id(session_id);
  hello->set_token(token);
  hello->set_client_name("test");
  hello->set_protocol_version(1);
  if (width > 0) {
    hello->mutable_viewport()->set_width(width);
    hello->mutable_viewport()->set_height(height);
  }
  return m;
}

// A camera turned by `yaw` radians about the y axis from the top view, looking at the origin.
inline v1::ClientMessage camera_message(std::uint64_t seq, double yaw, double target_x = 0.0) {
  v1::ClientMessage m;
  m.set_seq(seq);
  auto* c = m.mutable_camera();
  c->set_view_id(0);
  c->mutable_target()->set_x(target_x);
  c->mutable_orientation()->set_w(std::cos(yaw / 2));
  c->mutable_orientation()->set_y(std::sin(yaw / 2));
  c->set_distance(50.0);
  c->set_fov_y_deg(30.0);
  c->set_ortho_height_um(10.0);
  c->set_projection(v1::PROJECTION_ORTHOGRAPHIC);
  return m;
}

inline v1::ClientMessage ack_message(std::uint64_t seq, std::uint64_t frame_seq) {
  v1::ClientMessage m;
  m.set_seq(seq);
  m.mutable_frame_ack()->set_view_id(0);
  m.mutable_frame_ack()->set_seq(frame_seq);
  return m;
}

}  // namespace fluocast::test
