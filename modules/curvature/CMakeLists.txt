brainmatch_module(curvature
  SOURCES src/curvature.cpp
  PUBLIC_DEPS brainmatch::mesh
  TEST_DEPS brainmatch::isosurface brainmatch::hierarchy)
target_compile_definitions(brainmatch_curvature PRIVATE _USE_MATH_DEFINES)

brainmatch_test(curvature_tests SOURCES tests/curvature_test.cpp
  DEPS brainmatch::testing)
target_compile_definitions(curvature_tests PRIVATE _USE_MATH_DEFINES)
