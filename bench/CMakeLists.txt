# Google Benchmark executables: speed is measured here, never in timed tests.
find_package(benchmark REQUIRED)
add_executable(ehatune_bench bench_core.cpp)
target_link_libraries(ehatune_bench PRIVATE ehatune::core benchmark::benchmark ehatune_warnings)
