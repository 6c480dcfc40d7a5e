// Derived channels of streamed channels end to end (issue #9): the real binary serving a 20 MiB
// two-channel raw NRRD under --cache-mb 16, so its channels are streamed from disk. Over the
// WebSocket, a channel calculation and an extracted selection become new channels. Each is
// written as a raw NRRD in the state directory, whose voxels the test checks one by one. The new
// channel is streamed and drawn in bricks within the budgets (/metrics), and it is back after a
// restart.
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "core/volume.hpp"
#include "expect_join.hpp"
#include "io/open_dataset.hpp"
#include "metrics_page.hpp"
#include "noting_client.hpp"
#include "server_process.hpp"
#include "ws_test_client.hpp"

namespace fluocast::test {
namespace {

namespace v1 = fluocast::v1;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr int kX = 256, kY = 256, kZ = 160;  // two u8 channels: 20 MiB, over --cache-mb 16
constexpr int kView = 64;
constexpr double kMiB = 1024.0 * 1024.0;

int value_of(int channel, int x, int y, int z) {
  // A bright ball in each channel, overlapping in the middle; dark elsewhere (bricks are culled).
  const int cx = channel == 0 ? 118 : 138;
  const int dx = x - cx, dy = y - 128, dz = z - 80;
  const int d2 = dx * dx + dy * dy + dz * dz;
  return d2 < 50 * 50 ? 200 - d2 / 20 : 0;
}

void write_pair(const fs::path& path) {
  std::ofstream out(path, std::ios::binary);
  out << "NRRD0004\ntype: uint8\ndimension: 4\nsizes: " << kX << " " << kY << " " << kZ
      << " 2\nkinds: domain domain domain list\nspacings: 0.5 0.5 1 nan\nencoding: raw\n\n";
  std::vector<char> plane(static_cast<std::size_t>(kX) * kY);
  for (int c = 0; c < 2; ++c)
    for (int z = 0; z < kZ; ++z) {
      for (int y = 0; y < kY; ++y)
        for (int x = 0; x < kX; ++x) plane[static_cast<std::size_t>(y) * kX + x] = static_cast<char>(value_of(c, x, y, z));
      out.write(plane.data(), static_cast<std::streamsize>(plane.size()));
    }
}

std::vector<std::string> serve_args(const fs::path& root) {
  return {"serve", "--data-root", root.string(), "--dataset", "pair.nrrd", "--port", "0", "--bind", "127.0.0.1",
          "--still-delay-ms", "50", "--cache-mb", "16", "--brick-cache-mb", "4", "--gpu-budget-mb", "32",
          "--state-dir", (root / "state").string()};
}

std::map<std::string, double> metrics_of(const ServerProcess& server) {
  auto got = get_metrics(server.port());
  EXPECT_TRUE(got.ok()) << (got.ok() ? "" : got.error().message);
  return got.ok() ? *got : std::map<std::string, double>{};
}

// The derived channel the server keeps in its state directory, read whole.
core::Volume stored_channel(const fs::path& state, const std::string& session, int k) {
  const fs::path path = state / "masks" / (session + ".d" + std::to_string(k) + ".nrrd");
  // The store's writer thread renames the finished file into place soon after the channel is added.
  for (int i = 0; i < 200 && !fs::exists(path); ++i) std::this_thread::sleep_for(50ms);
  auto dataset = io::open_dataset(path.string());
  EXPECT_TRUE(dataset.ok()) << path.filename() << ": " << (dataset.ok() ? "" : dataset.error().message);
  if (!dataset.ok()) return core::Volume();
  auto tp = (*dataset)->timepoint(0);
  EXPECT_TRUE(tp.ok());
  return *(*tp)->channels.front();
}

struct Peer : NotingClient<Peer> {
  std::vector<v1::JobProgress> progress;
  void note(const v1::ServerMessage& m) {
    ack(m);
    if (m.has_job_progress()) progress.push_back(m.job_progress());
  }
};

Peer join(const ServerProcess& server, const std::string& id = "", const std::string& token = "") {
  Peer p;
  static_cast<JoinedClient&>(p) = expect_join(server.port(), {id, token, kView, kView, "streamed-channels-test"});
  return p;
}

TEST(StreamedChannels, CalculationsAndExtractionsOfStreamedChannelsAreStreamedKeptAndRestored) {
  const fs::path root = fs::path(FLUOCAST_TEST_TMP) / ("streamed-channels-" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root);
  write_pair(root / "pair.nrrd");
  auto server = ServerProcess::start(FLUOCAST_BINARY, serve_args(root));
  ASSERT_TRUE(server.ok()) << server.error().message;
  Peer p = join(**server);
  ASSERT_NE(p.client, nullptr);
  ASSERT_EQ(p.welcome.dataset().channels_size(), 2);
  ASSERT_TRUE(p.until([](const v1::ServerMessage& m) { return m.has_frame(); })) << "no first frame";
  const std::string session = p.welcome.session_id();

  // A + B: refused before this change ("needs the whole channel in memory"); now a streamed channel.
  v1::ClientMessage calc;
  calc.set_seq(++p.seq);
  calc.mutable_channel_calculation()->set_op(v1::CHANNEL_OP_ADD);
  calc.mutable_channel_calculation()->set_channel_a(0);
  calc.mutable_channel_calculation()->set_channel_b(1);
  calc.mutable_channel_calculation()->set_name("sum");
  ASSERT_TRUE(p.client->send(calc));
  auto grown = p.grown_to(3);
  ASSERT_TRUE(grown);
  EXPECT_EQ(grown->channels(2).name(), "sum");
  const bool done = std::any_of(p.progress.begin(), p.progress.end(), [](const v1::JobProgress& j) {
    return j.title() == "Channel calculation" && j.state() == v1::JOB_STATE_DONE && j.fraction() == 1.0f;
  });
  EXPECT_TRUE(done) << "the calculation reports its progress as a job";
  {
    const core::Volume sum = stored_channel(root / "state", session, 2);
    ASSERT_EQ(sum.dims(), glm::ivec3(kX, kY, kZ));
    ASSERT_EQ(sum.type(), core::DataType::kU8);
    std::size_t wrong = 0;
    const auto voxels = sum.as<const std::uint8_t>();
    for (int z = 0; z < kZ; ++z)
      for (int y = 0; y < kY; ++y)
        for (int x = 0; x < kX; ++x) {
          const int expected = std::min(value_of(0, x, y, z) + value_of(1, x, y, z), 255);
          wrong += voxels[sum.index(x, y, z)] != expected ? 1 : 0;
        }
    EXPECT_EQ(wrong, 0u) << "A + B, voxel for voxel";
  }
  ASSERT_TRUE(p.until([](const v1::ServerMessage& m) { return m.has_frame(); })) << "frames go on with the new channel";

  // A selection on channel 0, extracted into a channel of its own.
  const v1::ClientMessage brush = make_stroke({++p.seq, 3, v1::BRUSH_TYPE_SELECT, 0.45, 0.49, 5, 2, 5, kView},
                                              p.welcome.scene().view().camera());
  ASSERT_TRUE(p.client->send(brush));
  auto selected = p.until([](const v1::ServerMessage& m) {
    return (m.has_selection_state() && m.selection_state().stroke_id() == 3) || m.has_error();
  });
  ASSERT_TRUE(selected && selected->has_selection_state()) << (selected ? selected->DebugString() : "timeout");
  const std::uint64_t selected_voxels = selected->selection_state().selected_voxels();
  ASSERT_GT(selected_voxels, 0u);
  v1::ClientMessage extract;
  extract.set_seq(++p.seq);
  extract.mutable_selection_command()->set_channel_index(0);
  extract.mutable_selection_command()->set_action(v1::SelectionCommand::ACTION_EXTRACT_TO_CHANNEL);
  ASSERT_TRUE(p.client->send(extract));
  grown = p.grown_to(4);
  ASSERT_TRUE(grown);
  {
    const core::Volume part = stored_channel(root / "state", session, 3);
    ASSERT_EQ(part.dims(), glm::ivec3(kX, kY, kZ));
    std::size_t kept = 0;
    std::size_t wrong = 0;
    const auto voxels = part.as<const std::uint8_t>();
    for (int z = 0; z < kZ; ++z)
      for (int y = 0; y < kY; ++y)
        for (int x = 0; x < kX; ++x) {
          const int v = voxels[part.index(x, y, z)];
          kept += v != 0 ? 1 : 0;
          wrong += v != 0 && v != value_of(0, x, y, z) ? 1 : 0;
        }
    EXPECT_EQ(wrong, 0u) << "kept voxels keep channel 0's values";
    EXPECT_EQ(kept, selected_voxels) << "exactly the selected voxels are kept (they are all above 0)";
  }
  ASSERT_TRUE(p.until([](const v1::ServerMessage& m) { return m.has_frame(); }));

  // Everything stayed streamed and within the budgets.
  auto m = metrics_of(**server);
  EXPECT_GT(m["fluocast_host_brick_reads_total"], 0);
  EXPECT_LE(m["fluocast_host_brick_peak_bytes"], 4.0 * kMiB) << "--brick-cache-mb 4";
  EXPECT_LE(m["fluocast_timepoint_cache_bytes"], 16.0 * kMiB) << "--cache-mb 16";
  EXPECT_LE(m["fluocast_gpu_brick_peak_bytes"], 32.0 * kMiB) << "--gpu-budget-mb 32";
  EXPECT_LE(m["fluocast_gpu_texture_bytes"], 2.0 * kMiB) << "no channel became a whole texture";
  RecordProperty("host_brick_peak_bytes", std::to_string(m["fluocast_host_brick_peak_bytes"]));

  // A restart brings both channels back, streamed from the same files.
  const std::string token = p.welcome.token();
  p.client.reset();
  EXPECT_EQ((*server)->stop(), 0);
  auto restarted = ServerProcess::start(FLUOCAST_BINARY, serve_args(root));
  ASSERT_TRUE(restarted.ok()) << restarted.error().message;
  Peer again = join(**restarted, session, token);
  ASSERT_EQ(again.welcome.session_id(), session);
  v1::DatasetInfo info = again.welcome.dataset();
  if (info.channels_size() < 4) {
    auto back = again.grown_to(4);
    ASSERT_TRUE(back) << "the derived channels were not restored";
    info = *back;
  }
  ASSERT_EQ(info.channels_size(), 4);
  EXPECT_EQ(info.channels(2).name(), "sum");
  EXPECT_EQ(info.channels(3).name(), grown->channels(3).name());
  EXPECT_TRUE(again.until([](const v1::ServerMessage& msg) { return msg.has_frame(); })) << "restored channels render";
  for (const auto& entry : fs::directory_iterator(root / "state" / "masks")) {
    EXPECT_EQ(entry.path().filename().string().find(".calc"), std::string::npos)
        << "no calculation file is left over: " << entry.path().filename();
  }
  again.client.reset();
  EXPECT_EQ((*restarted)->stop(), 0);
  fs::remove_all(root);
}

}  // namespace
}  // namespace fluocast::test
