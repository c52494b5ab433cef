brainmatch_module(morphometry
  SOURCES src/thickness.cpp src/label_table.cpp
  PUBLIC_DEPS brainmatch::mesh
  PRIVATE_DEPS brainmatch::matching brainmatch::core
  TEST_DEPS brainmatch::curvature brainmatch::matching)

brainmatch_test(morphometry_tests SOURCES tests/thickness_test.cpp tests/label_table_test.cpp
  DEPS brainmatch::testing)
