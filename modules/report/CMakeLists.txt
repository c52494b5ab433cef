# The report's stylesheet and script are kept as files and compiled in.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/assets/report.css REPORT_CSS)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/assets/report.js REPORT_JS)
configure_file(src/assets.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/assets.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS assets/report.css assets/report.js)

brainmatch_module(report
  SOURCES src/subject_report.cpp src/cohort_index.cpp src/viewer_data.cpp src/folder.cpp
          ${CMAKE_CURRENT_BINARY_DIR}/assets.cpp
  PUBLIC_DEPS brainmatch::volume
  PRIVATE_DEPS brainmatch::core brainmatch::mesh nlohmann_json::nlohmann_json)
target_include_directories(brainmatch_report PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)

brainmatch_test(report_tests SOURCES tests/report_test.cpp DEPS brainmatch::testing nlohmann_json::nlohmann_json)
