brainmatch_module(transfer
  SOURCES src/transfer.cpp src/label_statistics.cpp
  PUBLIC_DEPS brainmatch::matching brainmatch::mesh brainmatch::volume
  PRIVATE_DEPS brainmatch::core)

brainmatch_test(transfer_tests SOURCES tests/transfer_test.cpp
  DEPS brainmatch::transfer brainmatch::pipeline brainmatch::phantom brainmatch::curvature brainmatch::testing brainmatch::testing_phantom)
