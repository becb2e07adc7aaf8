# Google Benchmark executables: speed is measured here, never in timed tests.
find_package(benchmark REQUIRED)
add_executable(ehatune_bench bench_core.cpp)
target_link_libraries(ehatune_bench PRIVATE ehatune::core benchmark::benchmark ehatune_warnings)
# The durable job store's cost per iteration (SQLite on a file, fsync per commit).
add_executable(ehatune_bench_store bench_store.cpp)
target_link_libraries(ehatune_bench_store PRIVATE ehatune::server ehatune::wire
                      benchmark::benchmark benchmark::benchmark_main ehatune_warnings)
