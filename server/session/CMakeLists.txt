find_package(Boost 1.81 REQUIRED CONFIG)

add_library(fluocast_session
  client.cpp
  independent_view.cpp
  label_codec.cpp
  label_handler.cpp
  dataset_catalog.cpp
  dataset_handler.cpp
  derived_channel.cpp
  download_store.cpp
  frame_stages.cpp
  job_table.cpp
  log.cpp
  metrics.cpp
  mask_store.cpp
  render_handler.cpp
  scene_codec.cpp
  scene_json.cpp
  selection_codec.cpp
  selection_handler.cpp
  session.cpp
  session_control.cpp
  session_registry.cpp
  session_store.cpp
  time_handler.cpp
  tokens.cpp
  wire_format.cpp
  workbench_handler.cpp)
add_library(fluocast::session ALIAS fluocast_session)
target_compile_features(fluocast_session PUBLIC cxx_std_20)
# RenderThread is an interface (tests substitute a fake); render/ also gives the default scene.
# Asio comes header-only from Boost.
target_link_libraries(fluocast_session
  PUBLIC fluocast::core fluocast::io fluocast::render fluocast::label fluocast::protocol fluocast::stream fluocast::segment
         Boost::headers Threads::Threads
  PRIVATE fluocast::warnings)
target_compile_definitions(fluocast_session PUBLIC BOOST_ASIO_NO_DEPRECATED)
