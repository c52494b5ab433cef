brainmatch_module(brainmask
  SOURCES src/brainmask.cpp src/head.cpp src/morphology.cpp src/itk_steps.cpp
  PUBLIC_DEPS brainmatch::volume
  PRIVATE_DEPS brainmatch::core ${ITK_LIBRARIES}
  TEST_DEPS brainmatch::phantom)
# ITK stays inside this module's sources (house style, rule 6).
target_include_directories(brainmatch_brainmask SYSTEM PRIVATE ${ITK_INCLUDE_DIRS})

brainmatch_test(brainmask_tests SOURCES tests/brainmask_test.cpp
  DEPS brainmatch::testing)
