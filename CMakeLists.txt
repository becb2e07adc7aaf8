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
if(EHATUNE_BUILD_BENCHMARKS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
