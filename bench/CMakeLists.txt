# Google Benchmark executables: speed is measured here, never in timed tests.
find_package(benchmark REQUIRED)
add_executable(ehatune_bench bench_core.cpp)
target_link_libraries(ehatune_bench PRIVATE ehatune::core benchmark::benchmark ehatune_warnings)
# The durable job store's cost per iteration (SQLite on a file, fsync per commit).
add_executable(ehatune_bench_store bench_store.cpp)
target_link_libraries(ehatune_bench_store PRIVATE ehatune::server ehatune::wire
                      benchmark::benchmark benchmark::benchmark_main ehatune_warnings)
# The paper job over 10 seeds without and with the Nelder-Mead polish: cost, evaluations, time.
add_executable(ehatune_bench_quality bench_quality.cpp)
target_link_libraries(ehatune_bench_quality PRIVATE ehatune::core ehatune_warnings)
# The paper job beside pagmo2 (pso_gen + thread_bfe over the project's scalar simulation), in one
# process. pagmo2 (libpagmo-dev) is a benchmark-only dependency: found optionally, never needed by
# the product or the tests.
find_package(pagmo QUIET)
if(pagmo_FOUND)
  add_executable(ehatune_bench_paper bench_paper.cpp)
  target_link_libraries(ehatune_bench_paper PRIVATE ehatune::core Pagmo::pagmo benchmark::benchmark
                        ehatune_warnings)
else()
  message(STATUS "pagmo2 not found: ehatune_bench_paper (ehatune beside pagmo2) is not built")
endif()
