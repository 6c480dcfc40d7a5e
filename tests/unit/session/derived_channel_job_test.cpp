// A channel calculation of a streamed channel through a real Session (issue #9): it runs as a job
// off the strand with JobProgress; CancelJob stops it at its next slab with CANCELLED, no Error,
// no new channel and no file left; a calculation left alone adds the channel for every client.
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <memory>
#include <mutex>

#include <boost/asio/io_context.hpp>
#include <gtest/gtest.h>

#include "core/demo_dataset.hpp"
#include "fake_render_thread.hpp"
#include "io/io_thread_pool.hpp"
#include "session/client.hpp"
#include "session/session_registry.hpp"
#include "session_test_support.hpp"
#include "stream/encoder_pool.hpp"

namespace fluocast::test {
namespace {

using namespace std::chrono_literals;

// A channel "on disk" whose reads wait while the gate is closed.
class GatedSource final : public core::VoxelSource {
 public:
  explicit GatedSource(std::shared_ptr<const core::Volume> dense) : dense_(std::move(dense)) {}
  core::Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const override {
    std::unique_lock lock(mutex_);
    ++waiting_;
    changed_.notify_all();
    changed_.wait_for(lock, 20s, [this] { return open_; });
    --waiting_;
    lock.unlock();
    return dense_->read_box(origin, size, out);
  }
  void set_open(bool open) const {
    std::lock_guard lock(mutex_);
    open_ = open;
    changed_.notify_all();
  }
  int waiting() const {
    std::lock_guard lock(mutex_);
    return waiting_;
  }

 private:
  std::shared_ptr<const core::Volume> dense_;
  mutable std::mutex mutex_;
  mutable std::condition_variable changed_;
  mutable int waiting_ = 0;
  mutable bool open_ = true;
};

TEST(DerivedChannelJob, AStreamedCalculationIsAJobThatCancelsCleanlyOrAddsTheChannel) {
  // The demo, its channels streamed through gated sources.
  core::DemoOptions demo;
  demo.dims = {16, 16, 8};
  auto dense = core::make_demo_dataset(demo);
  auto dense_tp = *dense->timepoint(0);
  auto tp = std::make_shared<core::Timepoint>();
  std::vector<std::shared_ptr<const GatedSource>> sources;
  for (const auto& channel : dense_tp->channels) {
    auto source = std::make_shared<const GatedSource>(channel);
    sources.push_back(source);
    auto v = std::make_shared<core::Volume>(core::Volume::streamed(channel->dims(), channel->type(), channel->spacing_um(), source));
    v->set_range(channel->min_value(), channel->max_value());
    tp->channels.push_back(std::move(v));
  }
  session::SessionDataset dataset;
  dataset.dataset = core::Dataset::from_timepoints(dense->info(), {tp});
  dataset.name = "demo";
  dataset.timepoint = tp;

  boost::asio::io_context io;
  FakeRenderThread renderer(FakeRenderThread::Mode::kImmediate, 0.5);
  io::IoThreadPool workers(2, 16);  // the calculation runs here, off the strand
  auto pool = stream::EncoderPool::start({.threads = 1, .queue_capacity = 8});
  ASSERT_TRUE(pool.ok());
  std::unique_ptr<stream::EncoderPool> encoders = std::move(*pool);
  session::SessionServices services{&renderer, encoders.get(), "test"};
  services.workers = &workers;
  session::RegistryOptions options;
  options.session = quiet_options();
  auto registry = std::make_unique<session::SessionRegistry>(io.get_executor(), services, dataset, options);
  const auto pump_until = [&](const std::function<bool()>& done, std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      io.restart();
      io.poll();
      if (done()) return true;
      std::this_thread::sleep_for(200us);
    }
    return false;
  };
  TestClient client(*registry);
  client.send(hello_message(1, "", "", 64, 48));
  ASSERT_TRUE(pump_until([&] { return client.sink->count(v1::ServerMessage::kWelcome) == 1; }, 10s));
  const std::string session_id = client.sink->messages().front().welcome().session_id();
  // The join's histograms read every channel off the strand: done before the gate closes, so the
  // only read waiting below is the calculation's.
  ASSERT_TRUE(pump_until([&] { return client.sink->count(v1::ServerMessage::kHistogram) == tp->channels.size(); }, 10s));
  const auto progress_of = [&](std::uint64_t job, v1::JobState state) {
    for (const auto& m : client.sink->messages()) {
      if (m.has_job_progress() && m.job_progress().job_id() == job && m.job_progress().state() == state) return true;
    }
    return false;
  };
  const auto first_job = [&]() -> std::uint64_t {
    for (const auto& m : client.sink->messages()) {
      if (m.has_job_progress() && m.job_progress().title() == "Channel calculation") return m.job_progress().job_id();
    }
    return 0;
  };

  // Cancelled while its first slab is being read.
  sources[0]->set_open(false);
  v1::ClientMessage calc;
  calc.set_seq(2);
  calc.mutable_channel_calculation()->set_op(v1::CHANNEL_OP_INVERT);
  calc.mutable_channel_calculation()->set_channel_a(0);
  client.send(calc);
  ASSERT_TRUE(pump_until([&] { return first_job() != 0 && sources[0]->waiting() == 1; }, 10s))
      << "waiting on channel 0: " << sources[0]->waiting();
  const std::uint64_t job = first_job();
  EXPECT_TRUE(progress_of(job, v1::JOB_STATE_RUNNING));
  v1::ClientMessage cancel;
  cancel.set_seq(3);
  cancel.mutable_cancel_job()->set_job_id(job);
  client.send(cancel);
  pump_until([] { return false; }, 20ms);
  sources[0]->set_open(true);
  ASSERT_TRUE(pump_until([&] { return progress_of(job, v1::JOB_STATE_CANCELLED); }, 10s));
  pump_until([] { return false; }, 100ms);
  EXPECT_EQ(client.sink->count(v1::ServerMessage::kError), 0u) << "a cancel asked for is no error";
  for (const auto& m : client.sink->messages()) {
    EXPECT_FALSE(m.has_scene_state() && m.scene_state().dataset().channels_size() > 3) << "no channel was added";
  }
  std::error_code ec;
  const auto file = std::filesystem::temp_directory_path(ec) /
                    ("fluocast-" + session_id + ".calc" + std::to_string(job) + ".nrrd");
  EXPECT_FALSE(std::filesystem::exists(file)) << "the cancelled job left no file";

  // Left alone, the same calculation adds a fourth channel (streamed, so nothing is whole in memory).
  calc.set_seq(4);
  client.send(calc);
  ASSERT_TRUE(pump_until(
      [&] {
        for (const auto& m : client.sink->messages()) {
          if (m.has_scene_state() && m.scene_state().dataset().channels_size() == 4) return true;
        }
        return false;
      },
      10s));
  EXPECT_EQ(client.sink->count(v1::ServerMessage::kError), 0u);
  registry->close_all();
  pump_until([] { return false; }, 20ms);
}

}  // namespace
}  // namespace fluocast::test
