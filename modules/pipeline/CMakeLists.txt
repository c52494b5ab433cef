brainmatch_module(pipeline
  SOURCES src/surface_pipeline.cpp src/segment_outputs.cpp src/segment_run.cpp src/stored_output.cpp
    src/compare_pipeline.cpp src/lut.cpp src/atlas_folder.cpp src/transfer_run.cpp src/transfer_outputs.cpp
  FUZZED src/lut.cpp src/atlas_folder.cpp
  PUBLIC_DEPS brainmatch::volume brainmatch::brainmask brainmatch::hemisphere brainmatch::mesh brainmatch::hierarchy brainmatch::segmentation brainmatch::matching brainmatch::transfer
  PRIVATE_DEPS ZLIB::ZLIB brainmatch::isosurface brainmatch::morphometry brainmatch::core brainmatch::render brainmatch::report nlohmann_json::nlohmann_json Threads::Threads
  TEST_DEPS brainmatch::phantom brainmatch::morphometry)

brainmatch_test(pipeline_tests SOURCES tests/segment_phantom_test.cpp tests/surface_edge_test.cpp tests/thickness_phantom_test.cpp
  tests/surface_enclosed_test.cpp tests/lut_test.cpp tests/stored_output_test.cpp tests/label_kind_test.cpp
  DEPS brainmatch::testing)
