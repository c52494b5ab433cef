brainmatch_module(transfer
  SOURCES src/transfer.cpp src/fusion.cpp src/label_statistics.cpp
  PUBLIC_DEPS brainmatch::matching brainmatch::mesh brainmatch::volume
  PRIVATE_DEPS brainmatch::core
  TEST_DEPS brainmatch::pipeline brainmatch::phantom)

brainmatch_test(transfer_tests SOURCES tests/transfer_test.cpp tests/fusion_test.cpp
  DEPS brainmatch::testing brainmatch::testing_phantom)
