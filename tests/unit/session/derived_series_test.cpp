// Derived channels of a time series through a real Session: a channel calculation on
// a 3-timepoint in-memory dataset is kept as its recipe and made for every timepoint shown, so
// seeks back and forth and playback always render the full channel list, each derived channel's
// voxels equal the calculation on that timepoint's own channels (segment::calculate, and a
// hand-written subtraction), its display settings stay, a derived channel of a derived channel
// follows too, and bad requests get clear errors with the scene unchanged.
#include <algorithm>
#include <chrono>
#include <functional>
#include <memory>
#include <set>
#include <span>
#include <string>
#include <vector>

#include <boost/asio/io_context.hpp>
#include <gtest/gtest.h>

#include "core/histogram.hpp"
#include "fake_render_thread.hpp"
#include "io/io_thread_pool.hpp"
#include "segment/channel_calc.hpp"
#include "session/client.hpp"
#include "session/session_registry.hpp"
#include "session_test_support.hpp"
#include "stream/encoder_pool.hpp"

namespace fluocast::test {
namespace {

using namespace std::chrono_literals;

constexpr int kTimepoints = 3;
constexpr glm::ivec3 kDims{12, 10, 6};

// Channel c at timepoint t: different at every timepoint, so a channel made for the wrong one shows.
std::uint8_t value_of(int c, int t, int x, int y, int z) {
  if (c == 0) return static_cast<std::uint8_t>((x * 7 + y * 3 + z * 11 + t * 40) % 200 + 20);
  return static_cast<std::uint8_t>(((x + y + z) * 4) % 90 + t * 60);
}

std::shared_ptr<core::Dataset> three_timepoints() {
  std::vector<std::shared_ptr<const core::Timepoint>> tps;
  for (int t = 0; t < kTimepoints; ++t) {
    auto tp = std::make_shared<core::Timepoint>();
    tp->index = t;
    for (int c = 0; c < 2; ++c) {
      auto v = std::make_shared<core::Volume>(kDims, core::DataType::kU8);
      auto data = v->as<std::uint8_t>();
      for (int z = 0; z < kDims.z; ++z)
        for (int y = 0; y < kDims.y; ++y)
          for (int x = 0; x < kDims.x; ++x) data[v->index(x, y, z)] = value_of(c, t, x, y, z);
      v->compute_range();
      tp->channels.push_back(std::move(v));
    }
    tps.push_back(std::move(tp));
  }
  core::DatasetInfo info;
  info.name = "series";
  info.format = "test";
  info.dims = kDims;
  info.channel_count = 2;
  info.type = core::DataType::kU8;
  info.significant_bits = 8;
  info.channels = {{"c0", {}, {}, {1.0f, 0.0f, 0.0f}}, {"c1", {}, {}, {0.0f, 1.0f, 0.0f}}};
  return core::Dataset::from_timepoints(info, std::move(tps));
}

class DerivedSeries : public ::testing::Test {
 protected:
  void SetUp() override { start(three_timepoints()); }
  void start(std::shared_ptr<core::Dataset> source) {
    if (registry_) {
      registry_->close_all();
      pump_until([] { return false; }, 20ms);
      owner_.reset();
      registry_.reset();
    }
    auto pool = stream::EncoderPool::start({.threads = 1, .queue_capacity = 8});
    ASSERT_TRUE(pool.ok());
    encoders_ = std::move(*pool);
    source_ = std::move(source);
    session::SessionDataset dataset;
    dataset.dataset = source_;
    dataset.name = "series";
    dataset.timepoint = *source_->timepoint(0);
    session::SessionServices services{&renderer_, encoders_.get(), "test"};
    services.workers = &workers_;
    session::RegistryOptions options;
    options.session = quiet_options();
    registry_ = std::make_unique<session::SessionRegistry>(io_.get_executor(), services, dataset, options);
    owner_ = std::make_unique<TestClient>(*registry_);
    owner_->send(hello_message(1, "", "", 64, 48));
    ASSERT_TRUE(pump_until([&] { return owner_->sink->count(v1::ServerMessage::kWelcome) == 1; }));
    session_id_ = owner_->sink->messages().front().welcome().session_id();
  }
  void TearDown() override {
    registry_->close_all();
    pump_until([] { return false; }, 20ms);
  }

  bool pump_until(const std::function<bool()>& done, std::chrono::milliseconds timeout = 10s) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      io_.restart();
      io_.poll();
      if (done()) return true;
      std::this_thread::sleep_for(200us);
    }
    return false;
  }
  void send(TestClient& client, v1::ClientMessage m) {
    m.set_seq(++seq_);
    client.send(std::move(m));
  }
  static v1::ClientMessage calculation(v1::ChannelOp op, std::uint32_t a, std::uint32_t b = 0) {
    v1::ClientMessage m;
    m.mutable_channel_calculation()->set_op(op);
    m.mutable_channel_calculation()->set_channel_a(a);
    m.mutable_channel_calculation()->set_channel_b(b);
    return m;
  }
  static v1::ClientMessage seek(std::uint32_t t) {
    v1::ClientMessage m;
    m.mutable_set_timepoint()->set_timepoint(t);
    return m;
  }
  // Waits for a SceneState whose dataset lists `channels` channels.
  bool channels_announced(int channels) {
    return pump_until([&] {
      for (const auto& m : owner_->sink->messages()) {
        if (m.has_scene_state() && m.scene_state().dataset().channels_size() == channels) return true;
      }
      return false;
    });
  }
  // Waits until a frame of timepoint t with `channels` channels was rendered; returns it.
  std::shared_ptr<const core::Timepoint> rendered_at(int t, std::size_t channels) {
    std::shared_ptr<const core::Timepoint> seen;
    pump_until([&] {
      auto [tp, scene] = renderer_.last_rendered();
      if (tp && tp->index == t && tp->channels.size() == channels && scene.channels.size() == channels) seen = tp;
      return seen != nullptr;
    });
    return seen;
  }
  std::size_t errors() const { return owner_->sink->errors().size(); }

  boost::asio::io_context io_;
  FakeRenderThread renderer_{FakeRenderThread::Mode::kImmediate, 0.5};
  io::IoThreadPool workers_{2, 16};
  std::unique_ptr<stream::EncoderPool> encoders_;
  std::shared_ptr<core::Dataset> source_;
  std::unique_ptr<session::SessionRegistry> registry_;
  std::unique_ptr<TestClient> owner_;
  std::string session_id_;
  std::uint64_t seq_ = 1;
};

// The dataset's own channel c at timepoint t.
const core::Volume& own(const std::shared_ptr<core::Dataset>& source, int t, int c) {
  return *(*source->timepoint(t))->channels[static_cast<std::size_t>(c)];
}

void expect_voxels(const core::Volume& actual, const core::Volume& expected, const std::string& what) {
  ASSERT_EQ(actual.dims(), expected.dims()) << what;
  ASSERT_EQ(actual.type(), expected.type()) << what;
  ASSERT_FALSE(actual.is_streamed()) << what;
  EXPECT_TRUE(std::equal(actual.bytes().begin(), actual.bytes().end(), expected.bytes().begin())) << what;
}

TEST_F(DerivedSeries, ACalculationIsMadeForEveryTimepointWhileSeekingAndPlaying) {
  // Channel 2 = c1 − c0, added at timepoint 0.
  send(*owner_, calculation(v1::CHANNEL_OP_SUBTRACT, 1, 0));
  ASSERT_TRUE(channels_announced(3)) << (errors() ? owner_->sink->errors()[0].message() : "no SceneState");
  EXPECT_EQ(errors(), 0u);
  for (const auto& m : owner_->sink->messages()) {
    if (m.has_scene_state() && m.scene_state().dataset().channels_size() == 3) {
      EXPECT_EQ(m.scene_state().dataset().timepoint_count(), static_cast<std::uint32_t>(kTimepoints));
    }
  }
  // Its colour is changed once; it stays through every timepoint below, like the dataset's own.
  v1::ClientMessage colour;
  for (const auto& m : owner_->sink->messages()) {
    if (m.has_scene_state() && m.scene_state().scene().channels_size() == 3) {
      *colour.mutable_set_channel_params()->mutable_params() = m.scene_state().scene().channels(2);
    }
  }
  colour.mutable_set_channel_params()->set_channel_index(2);
  colour.mutable_set_channel_params()->mutable_params()->mutable_color()->set_r(0.25f);
  send(*owner_, colour);
  pump_until([] { return false; }, 20ms);
  ASSERT_EQ(errors(), 0u) << owner_->sink->errors()[0].message();

  const auto check = [&](int t) {
    SCOPED_TRACE("timepoint " + std::to_string(t));
    auto tp = rendered_at(t, 3);
    ASSERT_TRUE(tp) << "a frame of timepoint " << t << " with the derived channel";
    auto expected = segment::calculate(segment::ChannelOp::kSubtract, own(source_, t, 1), &own(source_, t, 0));
    ASSERT_TRUE(expected.ok());
    expect_voxels(*tp->channels[2], *expected, "c1 - c0 by segment::calculate");
    // And by hand: u8 subtraction saturates at 0.
    const auto data = tp->channels[2]->as<std::uint8_t>();
    const auto a = own(source_, t, 1).as<std::uint8_t>();
    const auto b = own(source_, t, 0).as<std::uint8_t>();
    for (std::size_t i = 0; i < data.size(); ++i) {
      ASSERT_EQ(data[i], std::max(0, a[i] - b[i])) << "voxel " << i;
    }
    // The dataset's own channels are that timepoint's; the derived one keeps its colour.
    EXPECT_EQ(tp->channels[0].get(), &own(source_, t, 0));
    EXPECT_EQ(renderer_.last_rendered().second.channels[2].color.r, 0.25f);
  };
  check(0);
  for (int t : {2, 1, 0, 2, 1}) {  // scrubbing back and forth (later seeks hit the session's cache)
    send(*owner_, seek(static_cast<std::uint32_t>(t)));
    check(t);
  }

  // The histogram of the derived channel sent for a timepoint is that of the calculation there.
  ASSERT_TRUE(pump_until([&] {
    for (const auto& m : owner_->sink->messages()) {
      if (m.has_histogram() && m.histogram().channel_index() == 2 && m.histogram().timepoint() == 2) return true;
    }
    return false;
  }));
  auto expected_2 = segment::calculate(segment::ChannelOp::kSubtract, own(source_, 2, 1), &own(source_, 2, 0));
  const core::ChannelHistogram histogram = core::compute_histogram(*expected_2);
  for (const auto& m : owner_->sink->messages()) {
    if (!m.has_histogram() || m.histogram().channel_index() != 2 || m.histogram().timepoint() != 2) continue;
    ASSERT_EQ(m.histogram().counts_size(), core::kHistogramBins);
    for (int i = 0; i < core::kHistogramBins; ++i) EXPECT_EQ(m.histogram().counts(i), histogram.counts[i]) << "bin " << i;
  }

  // Playback at a rate the fake renderer keeps up with: every timepoint comes round with the
  // channel, its voxels those of that timepoint, and the colour set above.
  v1::ClientMessage play;
  play.mutable_playback()->set_playing(true);
  play.mutable_playback()->set_fps(60.0f);
  play.mutable_playback()->set_loop(true);
  send(*owner_, play);
  std::set<int> played;
  ASSERT_TRUE(pump_until(
      [&] {
        auto [tp, scene] = renderer_.last_rendered();
        if (!tp) return false;
        EXPECT_EQ(tp->channels.size(), 3u);
        EXPECT_EQ(scene.channels.size(), 3u);
        if (scene.channels.size() == 3) {
          EXPECT_EQ(scene.channels[2].color.r, 0.25f);
        }
        if (tp->channels.size() == 3) {
          auto expected = segment::calculate(segment::ChannelOp::kSubtract, own(source_, tp->index, 1),
                                             &own(source_, tp->index, 0));
          EXPECT_TRUE(std::equal(tp->channels[2]->bytes().begin(), tp->channels[2]->bytes().end(),
                                 expected->bytes().begin()))
              << "timepoint " << tp->index;
        }
        played.insert(tp->index);
        return played.size() == kTimepoints;
      },
      10s));
  v1::ClientMessage pause;
  pause.mutable_playback()->set_playing(false);
  pause.mutable_playback()->set_fps(60.0f);
  pause.mutable_playback()->set_loop(true);
  send(*owner_, pause);
  pump_until([] { return false; }, 20ms);
  EXPECT_EQ(errors(), 0u);
}

TEST_F(DerivedSeries, ADerivedChannelOfADerivedChannelFollowsEveryTimepoint) {
  send(*owner_, calculation(v1::CHANNEL_OP_ADD, 0, 1));  // channel 2 = c0 + c1
  ASSERT_TRUE(channels_announced(3));
  send(*owner_, calculation(v1::CHANNEL_OP_INVERT, 2));  // channel 3 = 1 − channel 2
  ASSERT_TRUE(channels_announced(4)) << (errors() ? owner_->sink->errors()[0].message() : "no SceneState");
  for (int t : {1, 2, 0}) {
    SCOPED_TRACE("timepoint " + std::to_string(t));
    send(*owner_, seek(static_cast<std::uint32_t>(t)));
    auto tp = rendered_at(t, 4);
    ASSERT_TRUE(tp);
    auto sum = segment::calculate(segment::ChannelOp::kAdd, own(source_, t, 0), &own(source_, t, 1));
    ASSERT_TRUE(sum.ok());
    auto inverted = segment::calculate(segment::ChannelOp::kInvert, *sum, nullptr);
    ASSERT_TRUE(inverted.ok());
    expect_voxels(*tp->channels[2], *sum, "c0 + c1");
    expect_voxels(*tp->channels[3], *inverted, "1 - (c0 + c1)");
  }
  EXPECT_EQ(errors(), 0u);
}

TEST_F(DerivedSeries, ASeekWhileTheChannelIsMadeWaitsForIt) {
  // Both messages reach the strand in one go: the calculation runs off the strand while the seek
  // arrives. The seek waits for the new channel (no "the dataset changed" failure) and then
  // shows timepoint 2 with it.
  send(*owner_, calculation(v1::CHANNEL_OP_MIN, 0, 1));
  send(*owner_, seek(2));
  ASSERT_TRUE(channels_announced(3)) << (errors() ? owner_->sink->errors()[0].message() : "no SceneState");
  auto tp = rendered_at(2, 3);
  ASSERT_TRUE(tp);
  auto expected = segment::calculate(segment::ChannelOp::kMin, own(source_, 2, 0), &own(source_, 2, 1));
  expect_voxels(*tp->channels[2], *expected, "min(c0, c1)");
  EXPECT_EQ(errors(), 0u);
}

TEST_F(DerivedSeries, BadRequestsGetClearErrorsAndChangeNothing) {
  const auto last_error = [&] { return owner_->sink->errors().back(); };
  // An operand that does not exist.
  send(*owner_, calculation(v1::CHANNEL_OP_SUBTRACT, 0, 5));
  ASSERT_TRUE(pump_until([&] { return errors() == 1; }));
  EXPECT_EQ(last_error().code(), "not_found");
  EXPECT_EQ(last_error().message(), "no such channel");
  // A viewer.
  auto session = registry_->find_by_id(session_id_);
  ASSERT_TRUE(session);
  TestClient viewer(*registry_);
  viewer.send(hello_message(1, session_id_, session->tokens().viewer));
  ASSERT_TRUE(pump_until([&] { return viewer.sink->count(v1::ServerMessage::kWelcome) == 1; }));
  send(viewer, calculation(v1::CHANNEL_OP_INVERT, 0));
  ASSERT_TRUE(pump_until([&] { return viewer.sink->errors().size() == 1; }));
  EXPECT_EQ(viewer.sink->errors()[0].code(), "permission_denied");
  // An extraction without a selection.
  v1::ClientMessage extract;
  extract.mutable_selection_command()->set_action(v1::SelectionCommand::ACTION_EXTRACT_TO_CHANNEL);
  extract.mutable_selection_command()->set_channel_index(0);
  send(*owner_, extract);
  ASSERT_TRUE(pump_until([&] { return errors() == 2; }));
  EXPECT_EQ(last_error().message(), "the channel has no selection");
  for (const auto& m : owner_->sink->messages()) {
    EXPECT_FALSE(m.has_scene_state() && m.scene_state().dataset().channels_size() > 2) << "no channel was added";
  }

  // Eight derived channels at most; the ninth is refused and the session goes on with eight.
  for (int k = 0; k < 8; ++k) {
    send(*owner_, calculation(v1::CHANNEL_OP_INVERT, 0));
    ASSERT_TRUE(channels_announced(3 + k)) << k;
  }
  send(*owner_, calculation(v1::CHANNEL_OP_INVERT, 0));
  ASSERT_TRUE(pump_until([&] { return errors() == 3; }));
  EXPECT_EQ(last_error().code(), "resource_exhausted");
  EXPECT_EQ(last_error().message(), "too many derived channels");
  send(*owner_, seek(2));
  auto tp = rendered_at(2, 10);
  ASSERT_TRUE(tp) << "timepoint 2 with the eight derived channels";
  auto inverted = segment::calculate(segment::ChannelOp::kInvert, own(source_, 2, 0), nullptr);
  expect_voxels(*tp->channels[9], *inverted, "the eighth");
  EXPECT_EQ(errors(), 3u);
}

// Reads a dense volume box by box, as a channel streamed from disk would be.
class DenseSource final : public core::VoxelSource {
 public:
  explicit DenseSource(std::shared_ptr<const core::Volume> dense) : dense_(std::move(dense)) {}
  core::Status read_box(glm::ivec3 origin, glm::ivec3 size, std::span<std::byte> out) const override {
    return dense_->read_box(origin, size, out);
  }

 private:
  std::shared_ptr<const core::Volume> dense_;
};

TEST_F(DerivedSeries, AStreamedTimeSeriesRefusesNewChannelsClearlyAndGoesOn) {
  auto dense = three_timepoints();
  std::vector<std::shared_ptr<const core::Timepoint>> tps;
  for (int t = 0; t < kTimepoints; ++t) {
    auto tp = std::make_shared<core::Timepoint>();
    tp->index = t;
    for (const auto& channel : (*dense->timepoint(t))->channels) {
      auto v = std::make_shared<core::Volume>(core::Volume::streamed(channel->dims(), channel->type(), channel->spacing_um(),
                                                                     std::make_shared<const DenseSource>(channel)));
      v->set_range(channel->min_value(), channel->max_value());
      tp->channels.push_back(std::move(v));
    }
    tps.push_back(std::move(tp));
  }
  start(core::Dataset::from_timepoints(dense->info(), std::move(tps)));
  send(*owner_, calculation(v1::CHANNEL_OP_SUBTRACT, 1, 0));
  ASSERT_TRUE(pump_until([&] { return errors() == 1; }));
  EXPECT_EQ(owner_->sink->errors()[0].code(), "unsupported");
  EXPECT_EQ(owner_->sink->errors()[0].message(),
            "new channels of a time series need channels held in memory; this one is streamed from disk (use a single "
            "timepoint or `fluocast segment`)");
  send(*owner_, seek(1));
  ASSERT_TRUE(rendered_at(1, 2)) << "the session goes on with the dataset's own channels";
  for (const auto& m : owner_->sink->messages()) {
    EXPECT_FALSE(m.has_scene_state() && m.scene_state().dataset().channels_size() > 2) << "no channel was added";
  }
}

// What label jobs (tracking) and movie exports read: the series dataset with its recipes, whose
// every timepoint has the derived channels.
TEST(MakeDerivedSeries, EveryTimepointReadThroughItHasTheDerivedChannels) {
  auto source = three_timepoints();
  session::DerivedRecipe inverted_c1 = [](const core::Timepoint& earlier) {
    return segment::calculate(segment::ChannelOp::kInvert, *earlier.channels[1], nullptr);
  };
  core::DatasetInfo info = source->info();
  info.channel_count = 3;
  info.channels.push_back({"inverted", {}, {}, {1.0f, 1.0f, 1.0f}});
  auto series = session::make_derived_series(
      info, [source](int t) { return source->timepoint(t); }, {inverted_c1}, 2);
  for (int t : {2, 0, 1}) {
    auto tp = series->timepoint(t);
    ASSERT_TRUE(tp.ok()) << tp.error().message;
    ASSERT_EQ((*tp)->channels.size(), 3u);
    EXPECT_EQ((*tp)->index, t);
    auto expected = segment::calculate(segment::ChannelOp::kInvert, own(source, t, 1), nullptr);
    expect_voxels(*(*tp)->channels[2], *expected, "timepoint " + std::to_string(t));
  }
  EXPECT_FALSE(series->timepoint(3).ok());
  // A timepoint with more channels than the recipes make is refused, not misread.
  auto grown = *series->timepoint(0);
  EXPECT_FALSE(session::apply_derived_recipes(grown, {}, 2).ok());
  // A recipe's error comes back as it is.
  session::DerivedRecipe failing = [](const core::Timepoint&) -> core::Result<core::Volume> {
    return core::make_error(core::ErrorCode::kNotFound, "the timepoint lacks an operand channel in memory");
  };
  auto failed = session::apply_derived_recipes(*source->timepoint(1), {failing}, 2);
  ASSERT_FALSE(failed.ok());
  EXPECT_EQ(failed.error().message, "the timepoint lacks an operand channel in memory");
}

}  // namespace
}  // namespace fluocast::test
