brainmatch_module(morphometry
  SOURCES src/thickness.cpp
  PUBLIC_DEPS brainmatch::mesh
  PRIVATE_DEPS brainmatch::matching brainmatch::core)

brainmatch_test(morphometry_tests SOURCES tests/thickness_test.cpp
  DEPS brainmatch::testing)
