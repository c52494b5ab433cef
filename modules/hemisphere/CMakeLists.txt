brainmatch_module(hemisphere
  SOURCES src/midsagittal.cpp src/split.cpp
  PUBLIC_DEPS brainmatch::mesh brainmatch::volume
  PRIVATE_DEPS brainmatch::core
  TEST_DEPS brainmatch::isosurface)

brainmatch_test(hemisphere_tests SOURCES tests/midsagittal_test.cpp tests/split_test.cpp
  DEPS brainmatch::testing)
