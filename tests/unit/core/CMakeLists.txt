fluocast_add_gtest(NAME core_tests LABELS unit
  SOURCES camera_test.cpp volume_test.cpp scene_test.cpp demo_dataset_test.cpp json_text_test.cpp
  LIBS fluocast::core)
