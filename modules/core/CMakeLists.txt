brainmatch_module(core
  SOURCES src/version.cpp src/malloc_tuning.cpp src/output_names.cpp src/atomic_file.cpp src/output_folder.cpp src/png.cpp src/progress.cpp src/checksum.cpp src/parallel.cpp src/colour.cpp src/input_file.cpp src/deflate.cpp
  FUZZED src/input_file.cpp src/deflate.cpp
  PUBLIC_DEPS Threads::Threads
  PRIVATE_DEPS ZLIB::ZLIB PkgConfig::LIBDEFLATE nlohmann_json::nlohmann_json)
set(BRAINMATCH_CODE_URL "" CACHE STRING "Where brainmatch's source code is published (GeneratedBy CodeURL of cohort outputs)")
target_compile_definitions(brainmatch_core PRIVATE BRAINMATCH_VERSION="${PROJECT_VERSION}"
                                                   BRAINMATCH_CODE_URL="${BRAINMATCH_CODE_URL}")

brainmatch_test(core_tests SOURCES tests/atomic_file_test.cpp tests/png_test.cpp tests/deflate_test.cpp tests/parallel_test.cpp tests/colour_test.cpp
  DEPS ZLIB::ZLIB)
