fluocast_add_gtest(NAME segment_tests LABELS unit
  SOURCES brush_test.cpp stroke_geometry_test.cpp channel_calc_test.cpp mask_history_test.cpp
          reference_diffusion_test.cpp weight_map_test.cpp sparse_mask_file_test.cpp
          streamed_channel_calc_test.cpp
  LIBS fluocast::segment fluocast::reference_segment fluocast::io)
