brainmatch_module(render
  SOURCES src/render.cpp src/camera.cpp src/raster.cpp src/graph_overlay.cpp src/slices.cpp src/text.cpp
  PUBLIC_DEPS Eigen3::Eigen brainmatch::mesh brainmatch::volume brainmatch::core)

brainmatch_test(render_tests SOURCES tests/render_test.cpp tests/render_validate_test.cpp tests/slices_test.cpp
  DEPS brainmatch::testing)

# Benchmark (never a test): prints render times.
add_executable(bench_render bench/render_bench.cpp)
target_link_libraries(bench_render PRIVATE brainmatch::render)
target_compile_options(bench_render PRIVATE ${BRAINMATCH_WARNINGS})
set_target_properties(bench_render PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
