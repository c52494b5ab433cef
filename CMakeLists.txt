cmake_minimum_required(VERSION 3.18)
project(brainmatch VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(BRAINMATCH_WERROR "Treat warnings as errors" ON)
set(BRAINMATCH_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(BRAINMATCH_WERROR)
  list(APPEND BRAINMATCH_WARNINGS -Werror)
endif()

# Sanitizer and fuzzing builds (scripts/test --sanitize, scripts/fuzz; docs/reliability.md):
# BRAINMATCH_SANITIZE=address instruments everything with AddressSanitizer and
# UndefinedBehaviorSanitizer (any report fails the test), =thread with ThreadSanitizer.
# BRAINMATCH_FUZZ (clang, with =address) adds libFuzzer coverage and the fuzz/ targets.
set(BRAINMATCH_SANITIZE "" CACHE STRING "Sanitizers: empty, address (ASan + UBSan) or thread (TSan)")
option(BRAINMATCH_FUZZ "Build the libFuzzer targets in fuzz/ (clang, BRAINMATCH_SANITIZE=address)" OFF)
if(BRAINMATCH_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer
                      -fsanitize-ignorelist=${CMAKE_SOURCE_DIR}/cmake/sanitizer-ignorelist.txt)
  add_link_options(-fsanitize=address,undefined)
elseif(BRAINMATCH_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(NOT BRAINMATCH_SANITIZE STREQUAL "")
  message(FATAL_ERROR "BRAINMATCH_SANITIZE=${BRAINMATCH_SANITIZE}: use address or thread (or leave it empty)")
endif()
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  add_compile_options("SHELL:-include ${CMAKE_SOURCE_DIR}/cmake/itk_clang_shim.h")
endif()
if(BRAINMATCH_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang" OR NOT BRAINMATCH_SANITIZE STREQUAL "address")
    message(FATAL_ERROR "BRAINMATCH_FUZZ needs clang (CXX=clang++) and BRAINMATCH_SANITIZE=address")
  endif()
  # Coverage for the fuzzers is compiled into the readers they reach only (brainmatch_module's
  # FUZZED sources): on every source it slowed down the sanitizer suite's geometry, which no
  # fuzzer reaches.
  set(BRAINMATCH_FUZZ_COVERAGE -fsanitize=fuzzer-no-link)
endif()

# Third-party libraries, all from Debian packages (see scripts/setup).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)
find_package(Threads REQUIRED)
find_package(OpenMesh REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(ITK REQUIRED COMPONENTS
  ITKCommon ITKIOImageBase ITKIONIFTI ITKIONRRD ITKIOMeta ITKIOGDCM ITKIOMINC
  ITKSmoothing ITKRegistrationMethodsv4 ITKMetricsv4 ITKOptimizersv4 ITKBiasCorrection ITKTransform
  ITKImageGrid)
find_package(GTest REQUIRED)

enable_testing()

#! brainmatch_module(NAME SOURCES ... [FUZZED ...] [PUBLIC_DEPS ...] [PRIVATE_DEPS ...] [TEST_DEPS ...])
#! One static library per module, aliased brainmatch::NAME, headers under
#! modules/NAME/include/brainmatch/NAME/. TEST_DEPS (as ITK's itk_module(... TEST_DEPENDS ...))
#! names the other modules the module's tests use beyond its own dependencies; the module's
#! brainmatch_test() links the module and them, and may add only non-module libraries. A
#! module folder without a README.md (what it takes, returns and must never do) is an error.
#! FUZZED names the sources (of SOURCES) that the fuzz/ targets reach: the readers; with
#! -DBRAINMATCH_FUZZ=ON only they are compiled with libFuzzer's coverage.
function(brainmatch_module name)
  cmake_parse_arguments(M "" "" "SOURCES;FUZZED;PUBLIC_DEPS;PRIVATE_DEPS;TEST_DEPS" ${ARGN})
  if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/README.md)
    message(FATAL_ERROR "module ${name}: ${CMAKE_CURRENT_SOURCE_DIR}/README.md is missing; "
                        "every module says what it takes, what it returns and what it must never do")
  endif()
  add_library(brainmatch_${name} STATIC ${M_SOURCES})
  add_library(brainmatch::${name} ALIAS brainmatch_${name})
  target_include_directories(brainmatch_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
  target_link_libraries(brainmatch_${name} PUBLIC ${M_PUBLIC_DEPS} PRIVATE ${M_PRIVATE_DEPS})
  target_compile_options(brainmatch_${name} PRIVATE ${BRAINMATCH_WARNINGS})
  foreach(src IN LISTS M_FUZZED)
    if(NOT src IN_LIST M_SOURCES)
      message(FATAL_ERROR "module ${name}: FUZZED ${src} is not one of its SOURCES")
    endif()
  endforeach()
  if(BRAINMATCH_FUZZ AND M_FUZZED)
    set_source_files_properties(${M_FUZZED} PROPERTIES COMPILE_OPTIONS "${BRAINMATCH_FUZZ_COVERAGE}")
  endif()
  set_target_properties(brainmatch_${name} PROPERTIES BRAINMATCH_TEST_DEPS "${M_TEST_DEPS}")
  # For the brainmatch_test() calls of this folder.
  set(BRAINMATCH_CURRENT_MODULE ${name} PARENT_SCOPE)
endfunction()

#! brainmatch_test(NAME SOURCES ... [DEPS ...]): a GoogleTest executable registered with CTest,
#! linked with the folder's module, its TEST_DEPS and DEPS (test support and third-party
#! libraries only: another module used by the tests belongs in the module's TEST_DEPS).
function(brainmatch_test name)
  cmake_parse_arguments(T "" "" "SOURCES;DEPS" ${ARGN})
  if(NOT BRAINMATCH_CURRENT_MODULE)
    message(FATAL_ERROR "brainmatch_test(${name}): call it after brainmatch_module() in the module's folder")
  endif()
  foreach(dep IN LISTS T_DEPS)
    if(dep MATCHES "^brainmatch::" AND NOT dep MATCHES "^brainmatch::testing")
      message(FATAL_ERROR "brainmatch_test(${name}): ${dep} is a module; declare it in "
                          "brainmatch_module(${BRAINMATCH_CURRENT_MODULE} ... TEST_DEPS ...)")
    endif()
  endforeach()
  get_target_property(test_deps brainmatch_${BRAINMATCH_CURRENT_MODULE} BRAINMATCH_TEST_DEPS)
  if(NOT test_deps)
    set(test_deps "")
  endif()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE brainmatch::${BRAINMATCH_CURRENT_MODULE} ${test_deps} ${T_DEPS}
                                        GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests/support/include)
  target_compile_options(${name} PRIVATE ${BRAINMATCH_WARNINGS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  include(GoogleTest)
  gtest_discover_tests(${name} WORKING_DIRECTORY ${CMAKE_BINARY_DIR} DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(modules/core)
add_subdirectory(modules/volume)
add_subdirectory(modules/mesh)
add_subdirectory(modules/render)
add_subdirectory(modules/brainmask)
add_subdirectory(modules/isosurface)
add_subdirectory(modules/hierarchy)
add_subdirectory(modules/curvature)
add_subdirectory(modules/segmentation)
add_subdirectory(modules/matching)
add_subdirectory(modules/transfer)
add_subdirectory(modules/morphometry)
add_subdirectory(modules/hemisphere)

add_subdirectory(modules/report)
add_subdirectory(modules/pipeline)
add_subdirectory(modules/phantom)
add_subdirectory(modules/cohort)
add_subdirectory(apps/brainmatch)
add_subdirectory(tests)
add_subdirectory(bench)
if(BRAINMATCH_FUZZ)
  add_subdirectory(fuzz)
endif()
