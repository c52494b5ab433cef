# libFuzzer targets (scripts/fuzz TARGET SECONDS; docs/reliability.md). Built only with
# -DBRAINMATCH_FUZZ=ON, which instruments the readers they reach for coverage as well (the FUZZED
# sources of brainmatch_module).
function(brainmatch_fuzzer name)
  cmake_parse_arguments(F "" "" "DEPS" ${ARGN})
  add_executable(fuzz_${name} ${name}_fuzz.cpp)
  target_link_libraries(fuzz_${name} PRIVATE ${F_DEPS} brainmatch::core)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_compile_options(fuzz_${name} PRIVATE ${BRAINMATCH_WARNINGS} ${BRAINMATCH_FUZZ_COVERAGE})
  set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
endfunction()

brainmatch_fuzzer(nifti DEPS brainmatch::volume ZLIB::ZLIB)
brainmatch_fuzzer(gifti DEPS brainmatch::mesh)
brainmatch_fuzzer(graph_json DEPS brainmatch::segmentation)
brainmatch_fuzzer(manifest DEPS brainmatch::pipeline)
brainmatch_fuzzer(lut DEPS brainmatch::pipeline)
brainmatch_fuzzer(cohort_tsv DEPS brainmatch::cohort)
add_custom_target(fuzzers DEPENDS fuzz_nifti fuzz_gifti fuzz_graph_json fuzz_manifest fuzz_lut fuzz_cohort_tsv)
