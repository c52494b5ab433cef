brainmatch_module(mesh
  SOURCES src/triangle_mesh.cpp src/gifti.cpp src/adjacency.cpp
  FUZZED src/gifti.cpp
  PUBLIC_DEPS Eigen3::Eigen brainmatch::core)

brainmatch_test(mesh_tests SOURCES tests/topology_test.cpp tests/gifti_test.cpp)
