# Shared test support (analytic shapes) and the end-to-end tests of the command line.
add_library(brainmatch_testing STATIC support/src/shapes.cpp)
add_library(brainmatch::testing ALIAS brainmatch_testing)
target_include_directories(brainmatch_testing PUBLIC support/include)
target_link_libraries(brainmatch_testing PUBLIC brainmatch::volume brainmatch::mesh)
target_compile_definitions(brainmatch_testing PRIVATE _USE_MATH_DEFINES)

# Phantom subjects (surface job + segmentation) for the matching and transfer tests.
add_library(brainmatch_testing_phantom STATIC support/src/phantom_subject.cpp)
add_library(brainmatch::testing_phantom ALIAS brainmatch_testing_phantom)
target_include_directories(brainmatch_testing_phantom PUBLIC support/include)
target_link_libraries(brainmatch_testing_phantom PUBLIC brainmatch::pipeline brainmatch::phantom GTest::gtest)
target_compile_options(brainmatch_testing_phantom PRIVATE ${BRAINMATCH_WARNINGS})

find_program(SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
add_test(NAME cli.surface_end_to_end
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/surface_end_to_end.sh $<TARGET_FILE:brainmatch> ${SYSTEM_PYTHON3}
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
add_test(NAME cli.bad_input
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/bad_input.sh $<TARGET_FILE:brainmatch> ${SYSTEM_PYTHON3}
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
add_test(NAME cli.segment_end_to_end
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/segment_end_to_end.sh $<TARGET_FILE:brainmatch> ${SYSTEM_PYTHON3}
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
add_test(NAME cli.segment_threads
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/segment_threads.sh $<TARGET_FILE:brainmatch> ${SYSTEM_PYTHON3}
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
add_test(NAME cli.compare_end_to_end
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/compare_end_to_end.sh $<TARGET_FILE:brainmatch> ${SYSTEM_PYTHON3}
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
add_test(NAME cli.transfer_end_to_end
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/transfer_end_to_end.sh $<TARGET_FILE:brainmatch> ${SYSTEM_PYTHON3}
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
add_test(NAME cli.hemispheres
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/hemispheres.sh $<TARGET_FILE:brainmatch> ${SYSTEM_PYTHON3}
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
add_test(NAME cli.fusion_end_to_end
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/fusion_end_to_end.sh $<TARGET_FILE:brainmatch> ${SYSTEM_PYTHON3}
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(cli.fusion_end_to_end PROPERTIES COST 800)
add_test(NAME cli.output_unit
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/output_unit.sh $<TARGET_FILE:brainmatch>
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
add_test(NAME cli.bids_app
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/bids_app.sh $<TARGET_FILE:brainmatch> ${SYSTEM_PYTHON3}
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(cli.bids_app PROPERTIES COST 400)
add_test(NAME cli.bids_derivatives
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/bids_derivatives.sh $<TARGET_FILE:brainmatch> ${SYSTEM_PYTHON3}
          ${PROJECT_SOURCE_DIR}/tools/web/bids-validator.mjs
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
add_test(NAME cli.cohort_end_to_end
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/cohort_end_to_end.sh $<TARGET_FILE:brainmatch> ${SYSTEM_PYTHON3}
          ${CMAKE_CURRENT_SOURCE_DIR}/support/slurm-localhost
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(cli.cohort_end_to_end PROPERTIES COST 1000)
add_test(NAME cli.front_end
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/front_end.sh $<TARGET_FILE:brainmatch> ${SYSTEM_PYTHON3}
          ${CMAKE_SOURCE_DIR}/scripts
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(cli.front_end PROPERTIES COST 900)
add_test(NAME cli.oasis_heads
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/oasis_heads.sh $<TARGET_FILE:brainmatch> ${SYSTEM_PYTHON3}
          ${CMAKE_SOURCE_DIR}/scripts
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(cli.oasis_heads PROPERTIES COST 800 SKIP_RETURN_CODE 77)
add_test(NAME cli.report_pages
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/report_pages.sh $<TARGET_FILE:brainmatch> ${SYSTEM_PYTHON3}
          ${CMAKE_SOURCE_DIR}/tools/web
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
set_tests_properties(cli.report_pages PROPERTIES COST 700)
# The hostile-input corpus (docs/reliability.md): ~200 generated bad inputs, each under a
# virtual-memory bound and a timeout.
add_test(NAME cli.corpus
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/corpus/run.sh $<TARGET_FILE:brainmatch> ${SYSTEM_PYTHON3}
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
# About 45 s in Release; a sanitizer build runs every command 3-10 times slower, and the kill
# cases time an unkilled run of their command first (measured: over 300 s under ASan + UBSan).
if(BRAINMATCH_SANITIZE)
  set_tests_properties(cli.corpus PROPERTIES COST 300 TIMEOUT 1200)
else()
  set_tests_properties(cli.corpus PROPERTIES COST 300 TIMEOUT 300)
endif()
