brainmatch_module(volume
  SOURCES src/io.cpp src/nifti.cpp src/itk_io.cpp src/smooth.cpp src/isovalue.cpp
          src/resample.cpp src/pad.cpp src/sample.cpp
  FUZZED src/io.cpp src/nifti.cpp src/itk_io.cpp
  PUBLIC_DEPS Eigen3::Eigen brainmatch::core
  PRIVATE_DEPS ${ITK_LIBRARIES} ZLIB::ZLIB)
# ITK stays inside this module's sources (house style, rule 6).
target_include_directories(brainmatch_volume SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})

brainmatch_test(volume_tests
  SOURCES tests/nifti_io_test.cpp tests/bad_input_test.cpp tests/itk_io_test.cpp
          tests/isovalue_test.cpp tests/smooth_test.cpp tests/itk_writers.cpp tests/sample_test.cpp
  DEPS ${ITK_LIBRARIES} ZLIB::ZLIB)
target_include_directories(volume_tests SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})
