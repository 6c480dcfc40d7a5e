fluocast_add_gtest(NAME label_tests LABELS unit
  SOURCES id_shuffle_test.cpp brainbow_test.cpp components_test.cpp palette_test.cpp tracking_test.cpp batch_test.cpp
          sparse_components_test.cpp selection_components_test.cpp sparse_tracking_test.cpp tiled_brainbow_test.cpp
  LIBS fluocast::label fluocast::label_reference)
# Real confocal data (skips itself when /work/shared/data/real is absent).
fluocast_add_gtest(NAME label_real_data_tests LABELS unit
  SOURCES real_data_test.cpp
  LIBS fluocast::label fluocast::io)
# The default tracking preset on solid, dim and noisy moving cells (issue #8 notes).
fluocast_add_gtest(NAME label_preset_tests LABELS unit
  SOURCES tracking_preset_test.cpp
  LIBS fluocast::label fluocast::label_reference)
