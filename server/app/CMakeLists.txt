# The app module: CLI dispatch, one file per subcommand, and the fluocast binary (main only).
add_library(fluocast_app
  bench_command.cpp
  batch_support.cpp
  brainbow_command.cpp
  cli.cpp
  info_command.cpp
  render_command.cpp
  segment_command.cpp
  serve_command.cpp
  serve_options.cpp
  track_command.cpp)
add_library(fluocast::app ALIAS fluocast_app)
target_include_directories(fluocast_app PUBLIC ${PROJECT_SOURCE_DIR}/server)
target_compile_features(fluocast_app PUBLIC cxx_std_20)
target_compile_definitions(fluocast_app PRIVATE
  FLUOCAST_VERSION="${PROJECT_VERSION}"
  FLUOCAST_DEFAULT_WEB_ROOT="${PROJECT_SOURCE_DIR}/web-client/dist")
target_link_libraries(fluocast_app
  PUBLIC fluocast::net fluocast::session fluocast::render fluocast::io fluocast::gpu fluocast::stream fluocast::core
  PRIVATE fluocast::warnings)
# The batch commands (segment, brainbow, track) drive the engines directly.
target_link_libraries(fluocast_app PUBLIC fluocast::segment fluocast::label)

add_executable(fluocast main.cpp)
target_link_libraries(fluocast PRIVATE fluocast::app fluocast::warnings)
