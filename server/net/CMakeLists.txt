add_library(fluocast_net
  server.cpp
  static_files.cpp
  ws_connection.cpp)
add_library(fluocast::net ALIAS fluocast_net)
target_compile_features(fluocast_net PUBLIC cxx_std_20)
# Beast and Asio are header-only; Boost::headers comes through session. OpenSSL for direct TLS.
find_package(OpenSSL REQUIRED)
target_link_libraries(fluocast_net
  PUBLIC fluocast::session fluocast::core OpenSSL::SSL OpenSSL::Crypto
  PRIVATE fluocast::warnings)
