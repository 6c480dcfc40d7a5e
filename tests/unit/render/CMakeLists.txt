fluocast_add_gtest(NAME render_unit_tests LABELS unit
  SOURCES job_queue_test.cpp image_pool_test.cpp frame_setup_test.cpp default_scene_test.cpp brick_layout_test.cpp
    level_pyramid_test.cpp brick_loader_test.cpp streamed_pyramid_test.cpp occupancy_grid_test.cpp
    streamed_cells_test.cpp cell_worker_test.cpp
  LIBS fluocast::render fluocast::io fluocast::reference_render)
