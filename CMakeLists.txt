cmake_minimum_required(VERSION 3.25)
project(ehatune VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(EHATUNE_WARNINGS_AS_ERRORS "Treat compiler warnings as errors (on in CI)" OFF)
option(EHATUNE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(EHATUNE_BUILD_BENCHMARKS "Build the Google Benchmark executables" ON)
option(EHATUNE_BUILD_FUZZERS "Build the libFuzzer targets of fuzz/ (clang; ASan and UBSan)" OFF)

# Warnings for every target of the project; errors when asked (CI).
add_library(ehatune_warnings INTERFACE)
# Build tree only (the target is exported as a link-only dependency of the installed static
# libraries, and must not impose these on a lab tool); the C++-only ones only on C++ sources.
target_compile_options(ehatune_warnings INTERFACE
  "$<BUILD_INTERFACE:-Wall;-Wextra;-Wpedantic;-Wshadow;-Wconversion;-Wno-sign-conversion>"
  "$<BUILD_INTERFACE:$<$<COMPILE_LANGUAGE:CXX>:-Wnon-virtual-dtor;-Wold-style-cast>>")
if(EHATUNE_WARNINGS_AS_ERRORS)
  target_compile_options(ehatune_warnings INTERFACE $<BUILD_INTERFACE:-Werror>)
endif()

# Fuzzers: every target of the build instrumented for libFuzzer's coverage, ASan and UBSan (a
# build directory of its own: deploy/test.sh uses build-fuzz/); the fuzz targets link libFuzzer.
if(EHATUNE_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "EHATUNE_BUILD_FUZZERS needs clang (e.g. -DCMAKE_CXX_COMPILER=clang++-14 "
                        "-DCMAKE_C_COMPILER=clang-14), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(core)
add_subdirectory(wire)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(cli)

if(EHATUNE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
# After enable_testing(): its corpus replays are tests.
add_subdirectory(fuzz)
if(EHATUNE_BUILD_BENCHMARKS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
