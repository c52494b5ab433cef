brainmatch_module(phantom
  SOURCES src/phantom.cpp src/body.cpp src/soup.cpp src/grooves.cpp src/placer.cpp src/deformation.cpp
    src/output.cpp
  PUBLIC_DEPS brainmatch::volume brainmatch::mesh
  PRIVATE_DEPS brainmatch::isosurface brainmatch::core nlohmann_json::nlohmann_json
  TEST_DEPS brainmatch::isosurface brainmatch::core)

brainmatch_test(phantom_tests SOURCES tests/phantom_test.cpp
  DEPS nlohmann_json::nlohmann_json)
