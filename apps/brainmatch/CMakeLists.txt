add_executable(brainmatch main.cpp commands.cpp huge_pages.cpp
  commands/common.cpp
  commands/atlas_build.cpp
  commands/brainmask.cpp
  commands/cohort.cpp
  commands/compare.cpp
  commands/isovalue_check.cpp
  commands/phantom.cpp
  commands/segment.cpp
  commands/surface.cpp
  commands/transfer.cpp)
target_link_libraries(brainmatch PRIVATE brainmatch::cohort brainmatch::pipeline brainmatch::phantom brainmatch::render brainmatch::volume
                                         brainmatch::core CLI11::CLI11)
target_compile_options(brainmatch PRIVATE ${BRAINMATCH_WARNINGS})
