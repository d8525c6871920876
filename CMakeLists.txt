cmake_minimum_required(VERSION 3.18)
project(motslam LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(MOTSLAM_BUILD_TESTS "Build the C++ unit tests (GoogleTest)" ON)
option(MOTSLAM_BUILD_PYTHON "Build the pybind11 extension motslam._core" ON)
option(MOTSLAM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer (+ float-cast-overflow)" OFF)
option(MOTSLAM_SANITIZE_THREAD "Build with ThreadSanitizer, and the motslam_tsan_tests target (scripts/tsan.sh)" OFF)
# Through ccache where it is installed: scripts/ set its base directory to the checkout, so a
# fresh clone (CI) reuses the objects an earlier clone compiled with the same flags.
option(MOTSLAM_CCACHE "Compile through ccache when it is installed" ON)
if(MOTSLAM_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(MOTSLAM_CCACHE_PROGRAM ccache)
  if(MOTSLAM_CCACHE_PROGRAM)
    set(CMAKE_CXX_COMPILER_LAUNCHER ${MOTSLAM_CCACHE_PROGRAM})
  endif()
endif()
if(MOTSLAM_SANITIZE AND MOTSLAM_SANITIZE_THREAD)
  message(FATAL_ERROR "MOTSLAM_SANITIZE and MOTSLAM_SANITIZE_THREAD exclude each other")
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
# Only the OpenCV modules the engine uses, not the whole of OpenCV.
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
find_package(OpenCVModules REQUIRED COMPONENTS core imgproc features2d calib3d imgcodecs)

set(MOTSLAM_WARNINGS -Wall -Wextra -Wpedantic)
if(MOTSLAM_SANITIZE)
  # float-cast-overflow is not in "undefined": a NaN or out-of-range double cast to an int
  # (a pixel, a grid cell) is exactly the bad-input bug this build is for.
  add_compile_options(-fsanitize=address,undefined,float-cast-overflow -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
endif()
if(MOTSLAM_SANITIZE_THREAD)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
  # hamming_distance's target_clones resolver runs while the program is loaded, before the
  # ThreadSanitizer runtime is set up, and crashes when instrumented: that file (functions of
  # their arguments only, no shared state) is compiled without it.
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/cpp/src/features/orb_matcher.cc
                              PROPERTIES COMPILE_OPTIONS -fno-sanitize=thread)
endif()

# One version for the library and the package: pyproject.toml's (scikit-build-core passes it).
if(DEFINED SKBUILD_PROJECT_VERSION)
  set(MOTSLAM_VERSION "${SKBUILD_PROJECT_VERSION}")
else()
  file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml MOTSLAM_VERSION_LINE REGEX "^version = ")
  string(REGEX REPLACE "^version = \"([^\"]+)\".*" "\\1" MOTSLAM_VERSION "${MOTSLAM_VERSION_LINE}")
endif()

# The engine: a plain C++ library that knows nothing of Python.
file(GLOB_RECURSE MOTSLAM_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src/*.cc)
add_library(motslam_core STATIC ${MOTSLAM_CORE_SOURCES})
target_include_directories(motslam_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cpp/include)
target_link_libraries(motslam_core PUBLIC Eigen3::Eigen Ceres::ceres ${OpenCV_LIBS})
target_include_directories(motslam_core SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_compile_options(motslam_core PRIVATE ${MOTSLAM_WARNINGS})
target_compile_definitions(motslam_core PUBLIC MOTSLAM_VERSION="${MOTSLAM_VERSION}")

if(MOTSLAM_BUILD_PYTHON)
  find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  file(GLOB_RECURSE MOTSLAM_BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/bindings/*.cc)
  pybind11_add_module(_core ${MOTSLAM_BINDING_SOURCES})
  target_include_directories(_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/bindings)
  target_link_libraries(_core PRIVATE motslam_core)
  target_compile_options(_core PRIVATE ${MOTSLAM_WARNINGS})
  install(TARGETS _core LIBRARY DESTINATION motslam)
endif()

if(MOTSLAM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB_RECURSE MOTSLAM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/*.cc)
  if(MOTSLAM_TEST_SOURCES)
    add_executable(motslam_tests ${MOTSLAM_TEST_SOURCES})
    target_link_libraries(motslam_tests PRIVATE motslam_core GTest::gtest GTest::gtest_main)
    target_include_directories(motslam_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp)
    target_compile_options(motslam_tests PRIVATE ${MOTSLAM_WARNINGS})
    gtest_discover_tests(motslam_tests)
  endif()
  if(MOTSLAM_SANITIZE_THREAD)
    # Only the tests that run two threads: the ThreadSanitizer build stays short.
    add_executable(motslam_tsan_tests ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/slam/test_mapping_thread.cc
                                     ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/features/test_worker_threads.cc)
    target_link_libraries(motslam_tsan_tests PRIVATE motslam_core GTest::gtest GTest::gtest_main)
    target_include_directories(motslam_tsan_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp)
    target_compile_options(motslam_tsan_tests PRIVATE ${MOTSLAM_WARNINGS})
  endif()
endif()
