# ehatune::core — the numerical engine: plant, controllers, simulator, metrics, tuners.
# Knows nothing of HTTP or JSON. TBB and Highway (the lane kernel's SIMD) are private
# dependencies: no public header includes them.
find_package(hwy REQUIRED)
add_library(ehatune_core
  src/batch_evaluator.cpp
  src/controller.cpp
  src/eha_plant.cpp
  src/identification.cpp
  src/job.cpp
  src/lane_engine.cpp
  src/lane_kernel.cpp
  src/metrics.cpp
  src/nelder_mead.cpp
  src/objective.cpp
  src/paper_experiment.cpp
  src/problem.cpp
  src/pso.cpp
  src/reference.cpp
  src/rig_params.cpp
  src/rng.cpp
  src/robust.cpp
  src/scenarios.cpp
  src/simulator.cpp
  src/tuning_problem.cpp
  src/ziegler_nichols.cpp
)
add_library(ehatune::core ALIAS ehatune_core)
target_include_directories(ehatune_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(ehatune_core PUBLIC Eigen3::Eigen PRIVATE TBB::tbb hwy::hwy ehatune_warnings)
# src/ for the lane kernel, which foreach_target.h re-includes once per SIMD target.
target_include_directories(ehatune_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# Determinism across SIMD targets and the scalar path (README "Results and determinism"): no
# fused multiply-add contraction anywhere in the engine. Highway compiles the AVX2/AVX-512
# targets with FMA enabled by target attributes; with contraction off GCC still emits separate
# multiplies and adds, so every target rounds each operation as the scalar code does.
# No -march: one binary dispatches at run time (Highway).
target_compile_options(ehatune_core PRIVATE -ffp-contract=off)
set_target_properties(ehatune_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Not installed: the installed package (client/CMakeLists.txt) is the client without the engine.
