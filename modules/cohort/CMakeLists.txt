brainmatch_module(cohort
  SOURCES src/dataset.cpp src/plan.cpp src/status_file.cpp src/task.cpp src/local_engine.cpp src/slurm_engine.cpp
          src/collect.cpp src/citation.cpp
  FUZZED src/dataset.cpp
  PUBLIC_DEPS brainmatch::core brainmatch::volume
  PRIVATE_DEPS brainmatch::pipeline brainmatch::report brainmatch::render brainmatch::matching brainmatch::segmentation nlohmann_json::nlohmann_json
               Threads::Threads)

brainmatch_test(cohort_tests SOURCES tests/dataset_test.cpp tests/plan_test.cpp
  DEPS nlohmann_json::nlohmann_json)
