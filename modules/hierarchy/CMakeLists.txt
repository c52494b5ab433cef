brainmatch_module(hierarchy
  SOURCES src/hierarchy.cpp
  PUBLIC_DEPS brainmatch::mesh
  PRIVATE_DEPS OpenMeshCore)
target_compile_definitions(brainmatch_hierarchy PRIVATE _USE_MATH_DEFINES)

brainmatch_test(hierarchy_tests SOURCES tests/hierarchy_test.cpp
  DEPS brainmatch::hierarchy brainmatch::isosurface brainmatch::testing)
target_compile_options(brainmatch_hierarchy PRIVATE -Wno-maybe-uninitialized)  # false positive inside OpenMesh/Core/Utils/Property.hh
