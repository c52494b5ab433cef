add_executable(brainmatch main.cpp commands.cpp huge_pages.cpp)
target_link_libraries(brainmatch PRIVATE brainmatch::cohort brainmatch::pipeline brainmatch::phantom brainmatch::volume brainmatch::core CLI11::CLI11)
target_compile_options(brainmatch PRIVATE ${BRAINMATCH_WARNINGS})
