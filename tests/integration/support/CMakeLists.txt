# Test-side Beast client and server launcher shared by net unit tests, integration tests and the
# net benchmark (compiled once; the headers keep Beast out of the test files).
add_library(fluocast_test_net_support STATIC server_process.cpp ws_test_client.cpp metrics_page.cpp)
target_include_directories(fluocast_test_net_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fluocast_test_net_support
  PUBLIC fluocast::core fluocast::protocol
  PRIVATE fluocast::session fluocast::warnings)
