find_package(Boost 1.74 REQUIRED)
find_package(Qhull REQUIRED)
brainmatch_module(segmentation
  SOURCES src/segmentation.cpp src/segment_hierarchy.cpp src/graph.cpp src/convex_hull.cpp
  FUZZED src/graph.cpp
  PUBLIC_DEPS brainmatch::curvature brainmatch::hierarchy Boost::boost
  PRIVATE_DEPS brainmatch::core nlohmann_json::nlohmann_json Qhull::qhull_r
  TEST_DEPS brainmatch::isosurface)

brainmatch_test(segmentation_tests SOURCES tests/segmentation_test.cpp tests/graph_json_test.cpp
  DEPS brainmatch::testing)
target_compile_definitions(segmentation_tests PRIVATE _USE_MATH_DEFINES)
