fluocast_add_gtest(NAME net_tests LABELS unit
  SOURCES static_files_test.cpp server_test.cpp
  LIBS fluocast::net fluocast_test_net_support)
target_include_directories(net_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/unit/session)
