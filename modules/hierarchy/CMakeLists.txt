brainmatch_module(hierarchy
  SOURCES src/hierarchy.cpp
  PUBLIC_DEPS brainmatch::mesh
  TEST_DEPS brainmatch::isosurface)
target_compile_definitions(brainmatch_hierarchy PRIVATE _USE_MATH_DEFINES)

brainmatch_test(hierarchy_tests SOURCES tests/hierarchy_test.cpp
  DEPS brainmatch::testing)
