# Fuzz targets (libFuzzer): the job spec parser, the checkpoint (swarm state) reader and the HTTP
# request path of the service. Each source defines LLVMFuzzerTestOneInput; corpus/<target>/ holds
# its seeds (from the tests) and every crash input found, kept as regression cases.
#  - EHATUNE_BUILD_FUZZERS=ON (clang only): the libFuzzer executables, with ASan and UBSan;
#  - the test build: <target>_replay runs each target once over its corpus (ctest fuzz_corpus_*).
set(EHATUNE_FUZZ_TARGETS fuzz_job_spec fuzz_swarm_state fuzz_http_request)
set(EHATUNE_FUZZ_LIBS_fuzz_job_spec ehatune::wire)
set(EHATUNE_FUZZ_LIBS_fuzz_swarm_state ehatune::wire)
set(EHATUNE_FUZZ_LIBS_fuzz_http_request ehatune::server PkgConfig::HTTPLIB)

foreach(target IN LISTS EHATUNE_FUZZ_TARGETS)
  if(EHATUNE_BUILD_FUZZERS)
    add_executable(${target} ${target}.cpp)
    target_link_libraries(${target} PRIVATE ${EHATUNE_FUZZ_LIBS_${target}} ehatune_warnings)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
    target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/server/src)
  endif()
  if(EHATUNE_BUILD_TESTS)
    add_executable(${target}_replay ${target}.cpp replay_main.cpp)
    target_link_libraries(${target}_replay PRIVATE ${EHATUNE_FUZZ_LIBS_${target}} ehatune_warnings)
    target_include_directories(${target}_replay PRIVATE ${PROJECT_SOURCE_DIR}/server/src)
    add_test(NAME fuzz_corpus_${target}
             COMMAND ${target}_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})
    set_tests_properties(fuzz_corpus_${target} PROPERTIES LABELS fuzz TIMEOUT 120)
  endif()
endforeach()
