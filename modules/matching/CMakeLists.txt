find_package(Ceres REQUIRED)
find_package(nanoflann REQUIRED)
brainmatch_module(matching
  SOURCES src/alignment.cpp src/nearest.cpp src/graph_match.cpp src/deformation.cpp src/graph_solver.cpp src/atlas_map.cpp
  PUBLIC_DEPS brainmatch::segmentation Eigen3::Eigen
  PRIVATE_DEPS brainmatch::core Ceres::ceres nanoflann::nanoflann
  TEST_DEPS brainmatch::pipeline brainmatch::phantom)

brainmatch_test(matching_tests SOURCES tests/matching_test.cpp tests/graph_solver_test.cpp tests/nearest_test.cpp
  DEPS brainmatch::testing brainmatch::testing_phantom Ceres::ceres)
