#include "app/serve_options.hpp"

#include <unistd.h>

#include <filesystem>
#include <sstream>
#include <string>
#include <utility>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

#include "app/cli.hpp"

namespace fluocast::app {
namespace {

core::Result<ServeOptions> parse(std::vector<std::string_view> args) { return parse_serve_options(args); }

TEST(ServeOptions, DefaultsAndValues) {
  auto o = parse({"--demo"});
  ASSERT_TRUE(o.ok()) << o.error().message;
  EXPECT_EQ(o->port, 8080);
  EXPECT_EQ(o->bind, "127.0.0.1");
  EXPECT_EQ(o->demo_size, glm::ivec3(256, 256, 64));
  EXPECT_EQ(o->web_root, default_web_root());
  EXPECT_FALSE(o->web_root_explicit);
  auto p = parse({"--demo", "--port", "0", "--bind=0.0.0.0", "--demo-size", "64x32x16", "--still-delay-ms", "200",
                  "--frame-budget-ms=20", "--no-adaptive", "--allow-origin", "https://lab.example"});
  ASSERT_TRUE(p.ok()) << p.error().message;
  EXPECT_EQ(p->port, 0);
  EXPECT_EQ(p->bind, "0.0.0.0");
  EXPECT_EQ(p->demo_size, glm::ivec3(64, 32, 16));
  EXPECT_EQ(p->still_delay_ms, 200);
  EXPECT_EQ(p->frame_budget_ms, 20.0);
  EXPECT_FALSE(p->adaptive_quality);
  ASSERT_EQ(p->allowed_origins.size(), 1u);
  EXPECT_EQ(o->gpu_budget_mb, 0u);
  auto g = parse({"--demo", "--gpu-budget-mb", "512"});
  ASSERT_TRUE(g.ok()) << g.error().message;
  EXPECT_EQ(g->gpu_budget_mb, 512u);
  EXPECT_EQ(o->max_connections_per_address, 64);
  auto behind_proxy = parse({"--demo", "--max-connections-per-address", "1024"});
  ASSERT_TRUE(behind_proxy.ok()) << behind_proxy.error().message;
  EXPECT_EQ(behind_proxy->max_connections_per_address, 1024);
}

TEST(ServeOptions, BadOptionsGiveClearErrors) {
  auto expect_error = [](std::vector<std::string_view> args, std::string_view fragment) {
    auto o = parse_serve_options(args);
    ASSERT_FALSE(o.ok()) << "accepted: " << (args.empty() ? "" : args.back());
    EXPECT_NE(o.error().message.find(fragment), std::string::npos) << o.error().message;
  };
  expect_error({"--demo", "--port", "65536"}, "--port");
  expect_error({"--demo", "--port", "80x"}, "--port");
  expect_error({"--demo", "--port"}, "needs a value");
  expect_error({"--demo", "--bogus"}, "unknown option '--bogus'");
  expect_error({"--demo", "--demo-size", "64x64"}, "--demo-size");
  expect_error({"--demo", "--demo-size", "4x64x64"}, "--demo-size");
  expect_error({"--demo", "--bind", "localhost; rm"}, "--bind");
  expect_error({"--demo", "--web-root", "/definitely/not/here"}, "--web-root");
  expect_error({"--demo", "--data-root", "/definitely/not/here"}, "--data-root");
  expect_error({"--demo=yes"}, "takes no value");
  expect_error({"--demo", "--gpu-budget-mb", "-1"}, "--gpu-budget-mb");
  expect_error({}, "nothing to show");
  expect_error({"--dataset", "a.tif"}, "--data-root");
  expect_error({"--demo", "--max-connections-per-address", "0"}, "--max-connections-per-address");
  expect_error({"--demo", "--max-connections-per-address", "many"}, "--max-connections-per-address");
}

TEST(ServeOptions, DataRootsRepeatAndCacheOptionsParse) {
  const auto temp = std::filesystem::temp_directory_path();
  const auto a = temp / ("fluocast-roots-a-" + std::to_string(::getpid()));
  const auto b = temp / ("fluocast-roots-b-" + std::to_string(::getpid()));
  std::filesystem::create_directories(a);
  std::filesystem::create_directories(b);
  const std::string sa = a.string(), sb = b.string();
  auto o = parse({"--data-root", sa, "--data-root=" + sb, "--cache-mb", "64", "--prefetch", "0", "--max-volume-mb=100",
                  "--nrrd-cache-mb", "3000"});
  ASSERT_TRUE(o.ok()) << o.error().message;
  ASSERT_EQ(o->data_roots.size(), 2u);
  EXPECT_EQ(o->data_roots[0], a);
  EXPECT_EQ(o->data_roots[1], b);
  EXPECT_EQ(o->cache_mb, 64u);
  EXPECT_EQ(o->prefetch_timepoints, 0);
  EXPECT_EQ(o->max_volume_mb, 100u);
  EXPECT_EQ(o->nrrd_cache_mb, 3000u);
  EXPECT_TRUE(o->dataset.empty()) << "without --dataset sessions start on the demo";
  auto defaults = parse({"--data-root", sa, "--dataset", "x.tif"});
  ASSERT_TRUE(defaults.ok()) << defaults.error().message;
  EXPECT_EQ(defaults->cache_mb, 2048u);
  EXPECT_EQ(defaults->prefetch_timepoints, 4);
  EXPECT_EQ(defaults->nrrd_cache_mb, 65536u);
  EXPECT_EQ(defaults->dataset, "x.tif");
  for (auto [args, fragment] : std::vector<std::pair<std::vector<std::string>, std::string>>{
           {{"--data-root", sa, "--cache-mb", "0"}, "--cache-mb"},
           {{"--data-root", sa, "--cache-mb", "lots"}, "--cache-mb"},
           {{"--data-root", sa, "--prefetch", "65"}, "--prefetch"},
           {{"--data-root", sa, "--prefetch", "-1"}, "--prefetch"},
           {{"--data-root", sa, "--max-volume-mb", "0"}, "--max-volume-mb"},
           {{"--data-root", sa, "--nrrd-cache-mb", "0"}, "--nrrd-cache-mb"},
           {{"--data-root", sa, "--nrrd-cache-mb", "-5"}, "--nrrd-cache-mb"},
           {{"--data-root", sa, "--data-root", (a / "missing").string()}, "--data-root"}}) {
    std::vector<std::string_view> views(args.begin(), args.end());
    auto bad = parse_serve_options(views);
    ASSERT_FALSE(bad.ok()) << fragment;
    EXPECT_NE(bad.error().message.find(fragment), std::string::npos) << bad.error().message;
  }
  std::filesystem::remove_all(a);
  std::filesystem::remove_all(b);
}

TEST(ServeOptions, HelpListsEveryOptionWithItsDefault) {
  std::ostringstream out;
  print_serve_help(out);
  const std::string help = out.str();
  for (const char* option : {"--port N", "--bind ADDRESS", "--demo ", "--demo-size", "--data-root DIR", "--dataset",
                             "--web-root DIR", "--threads", "--encoder-threads", "--frame-budget-ms",
                             "--still-delay-ms", "--gpu-budget-mb", "--no-adaptive", "--cache-mb MB", "--prefetch N", "--max-volume-mb", "--nrrd-cache-mb MB", "--allow-origin", "--egl-platform", "--help"}) {
    EXPECT_NE(help.find(option), std::string::npos) << option;
  }
  EXPECT_NE(help.find("(default: 8080)"), std::string::npos);
  EXPECT_NE(help.find("(default: 127.0.0.1)"), std::string::npos);
  EXPECT_NE(help.find(default_web_root().string()), std::string::npos);
  auto o = parse({"--help"});
  ASSERT_TRUE(o.ok());
  EXPECT_TRUE(o->help);
}

TEST(Cli, VersionHelpAndUnknownCommands) {
  std::ostringstream out, err;
  std::vector<std::string_view> version{"--version"};
  EXPECT_EQ(run_cli(version, out, err), 0);
  EXPECT_EQ(out.str().rfind("fluocast ", 0), 0u);
  out.str("");
  std::vector<std::string_view> help{"--help"};
  EXPECT_EQ(run_cli(help, out, err), 0);
  for (const char* command : {"serve", "info", "render", "bench"}) EXPECT_NE(out.str().find(command), std::string::npos);
  // `fluocast --help` itself lists the server's options with their defaults (issue #2).
  for (const char* option : {"--port N", "--bind ADDRESS", "--demo ", "--data-root DIR", "--web-root DIR"}) {
    EXPECT_NE(out.str().find(option), std::string::npos) << option;
  }
  EXPECT_NE(out.str().find("(default: 8080)"), std::string::npos);
  EXPECT_NE(out.str().find("(default: 127.0.0.1)"), std::string::npos);
  std::vector<std::string_view> unknown{"frobnicate"};
  EXPECT_EQ(run_cli(unknown, out, err), 2);
  EXPECT_NE(err.str().find("unknown command 'frobnicate'"), std::string::npos);
  err.str("");
  std::vector<std::string_view> bad_serve{"serve", "--port", "-1"};
  EXPECT_EQ(run_cli(bad_serve, out, err), 2);
  EXPECT_NE(err.str().find("--port"), std::string::npos);
}

}  // namespace
}  // namespace fluocast::app
