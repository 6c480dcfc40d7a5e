// New channels on a time series end to end: the real binary serving a 3-timepoint,
// two-channel NRRD written at test time. A selection on channel 0 is painted and exported, then a
// channel calculation (c1 − c0) and the extracted selection become channels 2 and 3. Seeking
// 0 → 2 → 1, frames keep coming and the histograms the server sends for the derived channels at
// each timepoint equal those of the same operation computed here on that timepoint's voxels (each
// voxel value has its own bin, and the timepoints differ). A restart with the state directory
// shows the dataset's own channels (recipes are not stored) and the session works on.
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/histogram.hpp"
#include "core/volume.hpp"
#include "expect_join.hpp"
#include "io/open_dataset.hpp"
#include "noting_client.hpp"
#include "server_process.hpp"
#include "ws_test_client.hpp"

namespace fluocast::test {
namespace {

namespace v1 = fluocast::v1;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr int kX = 32, kY = 24, kZ = 8, kTimepoints = 3;
constexpr int kView = 64;

// Never 0, so a voxel of the extracted channel is non-zero exactly where the selection is.
int value_of(int c, int t, int x, int y, int z) {
  if (c == 0) return (x * 5 + y * 3 + z * 7 + t * 50) % 230 + 10;
  return (x * 2 + y * 9 + z * 4 + t * 70) % 240 + 5;
}

// Channels interleaved (first axis), timepoints last.
void write_series(const fs::path& path) {
  std::ofstream out(path, std::ios::binary);
  out << "NRRD0004\ntype: uint8\ndimension: 5\nsizes: 2 " << kX << " " << kY << " " << kZ << " " << kTimepoints
      << "\nkinds: list domain domain domain time\nspacings: nan 1 1 1 nan\nencoding: raw\n\n";
  for (int t = 0; t < kTimepoints; ++t)
    for (int z = 0; z < kZ; ++z)
      for (int y = 0; y < kY; ++y)
        for (int x = 0; x < kX; ++x)
          for (int c = 0; c < 2; ++c) out.put(static_cast<char>(value_of(c, t, x, y, z)));
}

std::vector<std::string> serve_args(const fs::path& root) {
  return {"serve",       "--data-root", (root / "data").string(), "--dataset",  "series.nrrd", "--port", "0",
          "--bind",      "127.0.0.1",   "--state-dir",            (root / "state").string(), "--no-adaptive",
          "--still-delay-ms", "50"};
}

struct Peer : NotingClient<Peer> {
  std::vector<v1::Histogram> histograms;
  std::vector<std::uint32_t> frame_timepoints;
  void note(const v1::ServerMessage& m) {
    ack(m);
    if (m.has_frame()) frame_timepoints.push_back(m.frame().timepoint());
    if (m.has_histogram()) histograms.push_back(m.histogram());
  }
  // The newest histogram of `channel` at `t` (waiting for one if none came yet).
  std::optional<v1::Histogram> histogram_of(std::uint32_t channel, std::uint32_t t) {
    const auto find = [&]() -> std::optional<v1::Histogram> {
      for (auto it = histograms.rbegin(); it != histograms.rend(); ++it) {
        if (it->channel_index() == channel && it->timepoint() == t) return *it;
      }
      return std::nullopt;
    };
    if (auto h = find()) return h;
    until([&](const v1::ServerMessage& m) {
      return m.has_error() || (m.has_histogram() && m.histogram().channel_index() == channel && m.histogram().timepoint() == t);
    });
    return find();
  }
  void seek(std::uint32_t t) {
    v1::ClientMessage m;
    m.set_seq(++seq);
    m.mutable_set_timepoint()->set_timepoint(t);
    ASSERT_TRUE(client->send(m));
  }
  bool frame_at(std::uint32_t t) {
    return until([&](const v1::ServerMessage& m) { return m.has_error() || (m.has_frame() && m.frame().timepoint() == t); })
        .has_value() && frame_timepoints.back() == t;
  }
};

Peer join(const ServerProcess& server, const std::string& id = "", const std::string& token = "") {
  Peer p;
  static_cast<JoinedClient&>(p) = expect_join(server.port(), {id, token, kView, kView});
  return p;
}

// The histogram of the channel made by `value` (voxel -> stored value) as the server computes it.
template <typename F>
core::ChannelHistogram expected_histogram(F value) {
  core::Volume v({kX, kY, kZ}, core::DataType::kU8);
  auto data = v.as<std::uint8_t>();
  for (int z = 0; z < kZ; ++z)
    for (int y = 0; y < kY; ++y)
      for (int x = 0; x < kX; ++x) data[v.index(x, y, z)] = static_cast<std::uint8_t>(value(x, y, z));
  v.compute_range();
  return core::compute_histogram(v);
}

void expect_histogram(const std::optional<v1::Histogram>& actual, const core::ChannelHistogram& expected,
                      const std::string& what) {
  ASSERT_TRUE(actual) << what;
  ASSERT_EQ(actual->counts_size(), core::kHistogramBins) << what;
  int differing = 0;
  for (int i = 0; i < core::kHistogramBins; ++i) differing += actual->counts(i) != expected.counts[i] ? 1 : 0;
  EXPECT_EQ(differing, 0) << what;
  EXPECT_EQ(actual->voxels(), expected.voxels) << what;
}

TEST(DerivedSeries, ChannelsOfATimeSeriesFollowEverySeekAndARestartKeepsTheSession) {
  const fs::path root = fs::path(FLUOCAST_TEST_TMP) / ("derived-series-" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "data");
  write_series(root / "data" / "series.nrrd");

  auto server = ServerProcess::start(FLUOCAST_BINARY, serve_args(root));
  ASSERT_TRUE(server.ok()) << server.error().message;
  Peer p = join(**server);
  ASSERT_EQ(p.welcome.dataset().timepoint_count(), static_cast<std::uint32_t>(kTimepoints));
  ASSERT_EQ(p.welcome.dataset().channels_size(), 2);
  ASSERT_TRUE(p.until([](const v1::ServerMessage& m) { return m.has_frame(); }));

  // A selection on channel 0, and its mask as the client can download it.
  ASSERT_TRUE(p.client->send(make_stroke({++p.seq, 1, v1::BRUSH_TYPE_SELECT, 0.35, 0.65, 5, 4, 10, kView},
                                         p.welcome.scene().view().camera())));
  auto selected = p.until([](const v1::ServerMessage& m) {
    return (m.has_selection_state() && m.selection_state().stroke_id() == 1) || m.has_error();
  });
  ASSERT_TRUE(selected && selected->has_selection_state()) << (selected ? selected->DebugString() : "timeout");
  ASSERT_GT(selected->selection_state().selected_voxels(), 0u);
  v1::ClientMessage export_mask;
  export_mask.set_seq(++p.seq);
  export_mask.mutable_selection_command()->set_action(v1::SelectionCommand::ACTION_EXPORT_TIFF);
  ASSERT_TRUE(p.client->send(export_mask));
  auto exported = p.until([](const v1::ServerMessage& m) { return m.has_selection_export() || m.has_error(); });
  ASSERT_TRUE(exported && exported->has_selection_export()) << (exported ? exported->DebugString() : "timeout");
  const fs::path mask_file = root / "mask.tif";
  std::ofstream(mask_file, std::ios::binary) << exported->selection_export().tiff();
  auto mask_dataset = io::open_dataset(mask_file.string());
  ASSERT_TRUE(mask_dataset.ok()) << mask_dataset.error().message;
  auto mask_timepoint = (*mask_dataset)->timepoint(0);
  ASSERT_TRUE(mask_timepoint.ok());
  const core::Volume& mask = *(*mask_timepoint)->channels.at(0);
  ASSERT_EQ(mask.dims(), glm::ivec3(kX, kY, kZ));
  ASSERT_EQ(mask.type(), core::DataType::kU8);
  const auto selected_at = [&](int x, int y, int z) { return mask.as<std::uint8_t>()[mask.index(x, y, z)] != 0; };

  // Channel 2 = c1 − c0, channel 3 = the selection of channel 0, both made at timepoint 0.
  v1::ClientMessage calc;
  calc.set_seq(++p.seq);
  calc.mutable_channel_calculation()->set_op(v1::CHANNEL_OP_SUBTRACT);
  calc.mutable_channel_calculation()->set_channel_a(1);
  calc.mutable_channel_calculation()->set_channel_b(0);
  ASSERT_TRUE(p.client->send(calc));
  ASSERT_TRUE(p.grown_to(3));
  v1::ClientMessage extract;
  extract.set_seq(++p.seq);
  extract.mutable_selection_command()->set_channel_index(0);
  extract.mutable_selection_command()->set_action(v1::SelectionCommand::ACTION_EXTRACT_TO_CHANNEL);
  ASSERT_TRUE(p.client->send(extract));
  auto grown = p.grown_to(4);
  ASSERT_TRUE(grown);
  EXPECT_EQ(grown->timepoint_count(), static_cast<std::uint32_t>(kTimepoints));

  for (std::uint32_t t : {0u, 2u, 1u}) {
    SCOPED_TRACE("timepoint " + std::to_string(t));
    const int ti = static_cast<int>(t);
    if (t != 0) p.seek(t);
    ASSERT_TRUE(p.frame_at(t)) << "frames keep coming";
    expect_histogram(p.histogram_of(2, t), expected_histogram([&](int x, int y, int z) {
                       return std::max(value_of(1, ti, x, y, z) - value_of(0, ti, x, y, z), 0);
                     }),
                     "c1 - c0");
    expect_histogram(p.histogram_of(3, t), expected_histogram([&](int x, int y, int z) {
                       return selected_at(x, y, z) ? value_of(0, ti, x, y, z) : 0;
                     }),
                     "the selection of c0");
  }

  // A restart: the recipes are not stored, so the session comes back with the dataset's own two
  // channels at the timepoint it showed, and seeks and new channels work again.
  const std::string session = p.welcome.session_id();
  const std::string token = p.welcome.token();
  p.client.reset();
  EXPECT_EQ((*server)->stop(), 0);
  auto restarted = ServerProcess::start(FLUOCAST_BINARY, serve_args(root));
  ASSERT_TRUE(restarted.ok()) << restarted.error().message;
  Peer again = join(**restarted, session, token);
  ASSERT_EQ(again.welcome.session_id(), session);
  EXPECT_EQ(again.welcome.dataset().channels_size(), 2);
  EXPECT_EQ(again.welcome.scene().channels_size(), 2);
  ASSERT_TRUE(again.frame_at(1)) << "the restored session renders its timepoint";
  again.seek(2);
  ASSERT_TRUE(again.frame_at(2));
  v1::ClientMessage invert;
  invert.set_seq(++again.seq);
  invert.mutable_channel_calculation()->set_op(v1::CHANNEL_OP_INVERT);
  invert.mutable_channel_calculation()->set_channel_a(0);
  ASSERT_TRUE(again.client->send(invert));
  ASSERT_TRUE(again.grown_to(3));
  expect_histogram(again.histogram_of(2, 2),
                   expected_histogram([&](int x, int y, int z) { return 255 - value_of(0, 2, x, y, z); }), "1 - c0");
  again.client.reset();
  EXPECT_EQ((*restarted)->stop(), 0);
  fs::remove_all(root);
}

}  // namespace
}  // namespace fluocast::test
