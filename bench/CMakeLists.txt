# Benchmarks (never tests): they print times and ratios against a peer run in the same process.
add_executable(bench_hierarchy hierarchy_peer.cpp)
target_link_libraries(bench_hierarchy PRIVATE brainmatch::hierarchy brainmatch::mesh OpenMeshCore OpenMeshTools)
target_compile_options(bench_hierarchy PRIVATE -Wno-maybe-uninitialized)  # inside OpenMesh headers
set_target_properties(bench_hierarchy PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
add_executable(bench_marching_cubes marching_cubes_threads.cpp)
target_link_libraries(bench_marching_cubes PRIVATE brainmatch::isosurface brainmatch::volume)
set_target_properties(bench_marching_cubes PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
add_executable(bench_map_accuracy map_accuracy.cpp)
target_link_libraries(bench_map_accuracy PRIVATE brainmatch::pipeline)
set_target_properties(bench_map_accuracy PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
add_executable(bench_report report_cost.cpp)
target_link_libraries(bench_report PRIVATE brainmatch::report brainmatch::volume)
set_target_properties(bench_report PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
