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
  commands/transfer.cpp
  commands/report.cpp)
target_link_libraries(brainmatch PRIVATE brainmatch::cohort brainmatch::report brainmatch::pipeline brainmatch::phantom brainmatch::render brainmatch::volume
                                         brainmatch::core CLI11::CLI11)
target_compile_options(brainmatch PRIVATE ${BRAINMATCH_WARNINGS})

# niivue's bundle for the reports' viewer, from the npm packages scripts/setup installs
# (tools/web); copied beside the build's bin/ as share/niivue.umd.js with its licence.
set(BRAINMATCH_NIIVUE_DIR ${CMAKE_SOURCE_DIR}/tools/web/node_modules/@niivue/niivue)
if(EXISTS ${BRAINMATCH_NIIVUE_DIR}/dist/niivue.umd.js)
  add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/share/niivue.umd.js
    COMMAND ${CMAKE_COMMAND} -E copy ${BRAINMATCH_NIIVUE_DIR}/dist/niivue.umd.js ${CMAKE_BINARY_DIR}/share/niivue.umd.js
    DEPENDS ${BRAINMATCH_NIIVUE_DIR}/dist/niivue.umd.js
    COMMENT "niivue for the reports' viewer")
  add_custom_target(brainmatch_niivue ALL DEPENDS ${CMAKE_BINARY_DIR}/share/niivue.umd.js)
else()
  message(WARNING "niivue is not installed (${BRAINMATCH_NIIVUE_DIR}); the reports will have no 3-D viewer: run scripts/setup")
endif()
