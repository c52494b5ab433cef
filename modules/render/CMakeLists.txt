brainmatch_module(render
  SOURCES src/render.cpp
  PUBLIC_DEPS Eigen3::Eigen brainmatch::mesh brainmatch::core)

brainmatch_test(render_tests SOURCES tests/render_test.cpp)

# Benchmark (never a test): prints render times.
add_executable(bench_render bench/render_bench.cpp)
target_link_libraries(bench_render PRIVATE brainmatch::render)
target_compile_options(bench_render PRIVATE ${BRAINMATCH_WARNINGS})
set_target_properties(bench_render PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
