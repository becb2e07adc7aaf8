# GoogleTest suite. One executable per test file, each registered test by test with CTest.
#
#   ehatune_add_test(<name> <source>... [LIBS <lib>...] [SINGLE_PROCESS])
#
# builds <name> from the sources, links GTest::gtest_main, ehatune_warnings and the LIBS, and
# registers its tests with gtest_discover_tests (one CTest test, one process, per test case), or,
# with SINGLE_PROCESS, as one CTest test running the whole executable (for suites whose cases
# share one expensive computation). Add new test files with one call each, in the
# block of the component they test.

find_package(GTest REQUIRED)
include(GoogleTest)

function(ehatune_add_test name)
  cmake_parse_arguments(PARSE_ARGV 1 ARG "SINGLE_PROCESS" "" "LIBS")
  if(NOT ARG_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "ehatune_add_test(${name}): no source files given")
  endif()
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main ehatune_warnings)
  if(ARG_SINGLE_PROCESS)
    add_test(NAME ${name} COMMAND ${name})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

# --- core (ehatune::core) -----------------------------------------------------------------------
ehatune_add_test(test_rk4 test_rk4.cpp LIBS ehatune::core)
ehatune_add_test(test_eha_plant test_eha_plant.cpp LIBS ehatune::core)
ehatune_add_test(test_controller test_controller.cpp LIBS ehatune::core)
ehatune_add_test(test_metrics test_metrics.cpp LIBS ehatune::core)
ehatune_add_test(test_simulator test_simulator.cpp LIBS ehatune::core)
ehatune_add_test(test_ziegler_nichols test_ziegler_nichols.cpp LIBS ehatune::core)
ehatune_add_test(test_pso test_pso.cpp LIBS ehatune::core)
ehatune_add_test(test_tuning_problem test_tuning_problem.cpp LIBS ehatune::core)
# The paper scenario end to end: its cases share one 1.5e8-step tuning run.
ehatune_add_test(test_paper_experiment test_paper_experiment.cpp LIBS ehatune::core SINGLE_PROCESS)
# --- end core ------------------------------------------------------------------------------------

# --- spec (ehatune::spec) and cli (the ehatune executable) --------------------------------------
ehatune_add_test(test_job_spec test_job_spec.cpp LIBS ehatune::spec)
ehatune_add_test(test_result_json test_result_json.cpp LIBS ehatune::spec)
# Runs the real binary on temporary spec files.
ehatune_add_test(test_cli test_cli.cpp LIBS ehatune::spec)
target_compile_definitions(test_cli PRIVATE EHATUNE_BINARY="$<TARGET_FILE:ehatune>")
add_dependencies(test_cli ehatune)
# --- end spec and cli ----------------------------------------------------------------------------
