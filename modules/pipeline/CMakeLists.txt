brainmatch_module(pipeline
  SOURCES src/surface_pipeline.cpp
  PUBLIC_DEPS brainmatch::volume brainmatch::mesh brainmatch::hierarchy
  PRIVATE_DEPS brainmatch::isosurface brainmatch::core nlohmann_json::nlohmann_json)
