brainmatch_module(isosurface
  SOURCES src/marching_cubes.cpp
  PUBLIC_DEPS brainmatch::mesh brainmatch::volume
  PRIVATE_DEPS brainmatch::core)

brainmatch_test(isosurface_tests SOURCES tests/marching_cubes_test.cpp
  DEPS brainmatch::testing)
