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
# The lane engine against the scalar path on every SIMD target of this CPU (about 2 s).
ehatune_add_test(test_lane_engine test_lane_engine.cpp LIBS ehatune::core)
# The paper scenario end to end: its cases share one 1.5e8-step tuning run.
ehatune_add_test(test_paper_experiment test_paper_experiment.cpp LIBS ehatune::core SINGLE_PROCESS)
# --- end core ------------------------------------------------------------------------------------

# --- spec (ehatune::wire) and cli (the ehatune executable) --------------------------------------
ehatune_add_test(test_job_spec test_job_spec.cpp LIBS ehatune::wire)
ehatune_add_test(test_result_json test_result_json.cpp LIBS ehatune::wire)
# Constraints (Deb's rules), saturation_fraction and the h/10 re-check: short paper-rig jobs, ~1.5 s.
ehatune_add_test(test_constraints test_constraints.cpp LIBS ehatune::wire)
# Plant identification: replay bits, recovery of known parameters, determinism, spec/data
# errors, a real server and the CLI (~20 s: short fits on a 0.3 s step experiment).
ehatune_add_test(test_identification test_identification.cpp LIBS ehatune::server
                 PkgConfig::HTTPLIB)
target_compile_definitions(test_identification PRIVATE EHATUNE_BINARY="$<TARGET_FILE:ehatune>")
add_dependencies(test_identification ehatune)
# Robust tuning over plant scenarios: per-scenario bits vs separate runs, aggregates, Latin
# hypercube, threads/resume, bad specs through the server, one kill -9 of the real server (~10 s).
ehatune_add_test(test_robust_tuning test_robust_tuning.cpp
                 LIBS ehatune::server ehatune::wire PkgConfig::HTTPLIB SINGLE_PROCESS)
target_compile_definitions(test_robust_tuning PRIVATE EHATUNE_BINARY="$<TARGET_FILE:ehatune>")
add_dependencies(test_robust_tuning ehatune)
set_tests_properties(test_robust_tuning PROPERTIES TIMEOUT 180)
# Runs the real binary on temporary spec files.
ehatune_add_test(test_cli test_cli.cpp LIBS ehatune::wire)
target_compile_definitions(test_cli PRIVATE EHATUNE_BINARY="$<TARGET_FILE:ehatune>"
                                            EHATUNE_PROJECT_VERSION="${PROJECT_VERSION}")
add_dependencies(test_cli ehatune)
# --- end spec and cli ----------------------------------------------------------------------------

# --- server (ehatune::server, `ehatune serve`) ---------------------------------------------------
# The HTTP tests start the real service in-process on an ephemeral loopback port.
ehatune_add_test(test_job_manager test_job_manager.cpp LIBS ehatune::server)
# The progress view: fraction, elapsed time, ETA (server/src/job_json.hpp).
ehatune_add_test(test_job_json test_job_json.cpp LIBS ehatune::server)
target_include_directories(test_job_json PRIVATE ${PROJECT_SOURCE_DIR}/server/src)
ehatune_add_test(test_server_config test_server_config.cpp LIBS ehatune::server)
ehatune_add_test(test_server_api test_server_api.cpp LIBS ehatune::server PkgConfig::HTTPLIB)
ehatune_add_test(test_server_bad_requests test_server_bad_requests.cpp
                 LIBS ehatune::server PkgConfig::HTTPLIB)
ehatune_add_test(test_openapi test_openapi.cpp LIBS ehatune::server PkgConfig::HTTPLIB)
# openapi.json's JobSpec schema against the parser: 60+ specs through both, the schema checked by
# python3-jsonschema (tests/jobspec_schema.py); under a second.
ehatune_add_test(test_openapi_schema test_openapi_schema.cpp LIBS ehatune::wire)
target_compile_definitions(test_openapi_schema PRIVATE
  EHATUNE_OPENAPI_JSON="${PROJECT_SOURCE_DIR}/server/openapi.json"
  EHATUNE_SCHEMA_CHECK="${CMAKE_CURRENT_SOURCE_DIR}/jobspec_schema.py")
# The paper job through the server against the real `ehatune tune` (about 25 s on two cores).
ehatune_add_test(test_server_paper_job test_server_paper_job.cpp
                 LIBS ehatune::server PkgConfig::HTTPLIB SINGLE_PROCESS)
target_compile_definitions(test_server_paper_job PRIVATE EHATUNE_BINARY="$<TARGET_FILE:ehatune>")
add_dependencies(test_server_paper_job ehatune)
# The curl examples of the README's HTTP API section .
ehatune_add_test(test_readme_curl test_readme_curl.cpp LIBS ehatune::server PkgConfig::HTTPLIB)
target_compile_definitions(test_readme_curl PRIVATE EHATUNE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# `ehatune serve` as a process: settings, signals, exit status.
ehatune_add_test(test_serve_command test_serve_command.cpp LIBS ehatune::server PkgConfig::HTTPLIB)
target_compile_definitions(test_serve_command PRIVATE EHATUNE_BINARY="$<TARGET_FILE:ehatune>")
add_dependencies(test_serve_command ehatune)
# --- end server ----------------------------------------------------------------------------------

# --- store (durable jobs: SQLite, resume, auth, `ehatune serve` for real, deploy/) --------------
find_package(SQLite3 REQUIRED)
# The JobStore contract for every store, then SQLite: schema, migrations, transactions, and
# read-only, corrupt, full, foreign, newer and busy databases.
ehatune_add_test(test_sqlite_job_store test_sqlite_job_store.cpp
                 LIBS ehatune::server PkgConfig::HTTPLIB SQLite::SQLite3)
target_include_directories(test_sqlite_job_store PRIVATE ${PROJECT_SOURCE_DIR}/server/src)
# Resuming at exact points (a store dropped after k iterations), graceful shutdown, purge.
ehatune_add_test(test_job_resume test_job_resume.cpp LIBS ehatune::server PkgConfig::HTTPLIB)
# A store that refuses writes while the service runs: health, parked jobs, recovery.
ehatune_add_test(test_store_outage test_store_outage.cpp LIBS ehatune::server PkgConfig::HTTPLIB)
# A running job's history from the manager's memory, against the store's, byte for byte.
ehatune_add_test(test_history_memory test_history_memory.cpp LIBS ehatune::server)
# The HTTP front (issue 9): 300 followers + 100 half-open connections, the limits and their
# answers, keep-alive, ETag/304, reads while the store is stuck, history pages and events spliced
# byte for byte (also after a restart resumed the job), worker-nice idle, SIGTERM with an open
# stream (about 3 s in all).
ehatune_add_test(test_http_front test_http_front.cpp LIBS ehatune::server PkgConfig::HTTPLIB)
target_compile_definitions(test_http_front PRIVATE EHATUNE_BINARY="$<TARGET_FILE:ehatune>")
add_dependencies(test_http_front ehatune)
# Bearer tokens on every /v1 route of the route table.
ehatune_add_test(test_auth test_auth.cpp LIBS ehatune::server PkgConfig::HTTPLIB)
target_include_directories(test_auth PRIVATE ${PROJECT_SOURCE_DIR}/server/src)
# The real binary: configuration sources, --print-config, deploy/'s example config, startup
# errors of an unusable database, tokens from a file.
ehatune_add_test(test_serve_store test_serve_store.cpp LIBS ehatune::server PkgConfig::HTTPLIB)
target_compile_definitions(test_serve_store PRIVATE EHATUNE_BINARY="$<TARGET_FILE:ehatune>"
                           EHATUNE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_serve_store ehatune)
# The real binary killed -9 mid-job at two points (and with a cadence, and SIGTERM): the resumed
# job is bit-identical to `ehatune tune`; finished jobs survive restarts. One process: its cases
# share the reference run.
ehatune_add_test(test_crash_resume test_crash_resume.cpp
                 LIBS ehatune::server ehatune::wire PkgConfig::HTTPLIB SINGLE_PROCESS)
target_compile_definitions(test_crash_resume PRIVATE EHATUNE_BINARY="$<TARGET_FILE:ehatune>")
add_dependencies(test_crash_resume ehatune)
# Nelder-Mead polish: analytic problems, short polished paper-rig jobs (threads, resume through
# the JSON checkpoint), spec/result JSON, one kill -9 of the real server mid-polish (~15 s).
ehatune_add_test(test_polish test_polish.cpp LIBS ehatune::server ehatune::wire PkgConfig::HTTPLIB)
target_compile_definitions(test_polish PRIVATE EHATUNE_BINARY="$<TARGET_FILE:ehatune>")
add_dependencies(test_polish ehatune)
# 200 small jobs over 20 s on two threads, all succeeded, all there after a restart (~25 s).
ehatune_add_test(test_store_load test_store_load.cpp
                 LIBS ehatune::server ehatune::wire PkgConfig::HTTPLIB SINGLE_PROCESS)
target_compile_definitions(test_store_load PRIVATE EHATUNE_BINARY="$<TARGET_FILE:ehatune>")
add_dependencies(test_store_load ehatune)
# deploy/: systemd-analyze verify and security of the unit, the Dockerfile's stages, the install
# step on this build and the run-time packages of its libraries.
add_test(NAME test_deploy
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_deploy.sh ${PROJECT_SOURCE_DIR}
                 ${PROJECT_BINARY_DIR})
# Both `cmake --install` this build tree (its install_manifest.txt): one at a time.
set_tests_properties(test_deploy PROPERTIES RESOURCE_LOCK cmake_install)
# --- end store -----------------------------------------------------------------------------------

# --- client (ehatune::client, ehatune::c, the CLI against the service) --------------------------
# Every call against the real service in-process, and against tiny fake servers (503s, a broken
# event stream, nonsense, a port nothing listens on, a socket that never answers).
ehatune_add_test(test_client test_client.cpp LIBS ehatune::client ehatune::server PkgConfig::HTTPLIB)
# A job over TLS (tls-cert/tls-key, https:// and ClientOptions::ca_file) with a throw-away
# certificate made by the `openssl` command (about 1 s).
ehatune_add_test(test_tls test_tls.cpp LIBS ehatune::client ehatune::server PkgConfig::HTTPLIB)
# The C interface, tested in C (test_c_api.c) against the real service that the C++ driver
# starts; links the shared library a MATLAB or Python tool would load.
ehatune_add_test(test_c_api test_c_api_driver.cpp test_c_api.c
                 LIBS ehatune::c ehatune::server PkgConfig::HTTPLIB)
set_source_files_properties(test_c_api.c PROPERTIES LANGUAGE C)
set_target_properties(test_c_api PROPERTIES C_STANDARD 11 C_EXTENSIONS OFF)
# The `ehatune` service commands as processes against the real service: plain output and exit
# codes in a pipe, the progress bar and the Ctrl-C prompt in a pseudo-terminal (`script`).
ehatune_add_test(test_cli_remote test_cli_remote.cpp
                 LIBS ehatune::client ehatune::server PkgConfig::HTTPLIB)
target_compile_definitions(test_cli_remote PRIVATE EHATUNE_BINARY="$<TARGET_FILE:ehatune>")
add_dependencies(test_cli_remote ehatune)
# `ehatune paper --url` through the service equals `ehatune paper` here (one full paper run
# each way, about 25 s on two cores).
ehatune_add_test(test_cli_remote_paper test_cli_remote_paper.cpp
                 LIBS ehatune::server PkgConfig::HTTPLIB SINGLE_PROCESS)
target_compile_definitions(test_cli_remote_paper PRIVATE EHATUNE_BINARY="$<TARGET_FILE:ehatune>")
add_dependencies(test_cli_remote_paper ehatune)
# The installed package: `cmake --install` into a temporary prefix, build the example lab tool
# (client/examples/lab_tool) against it, and tune a job on the installed `ehatune serve`.
add_test(NAME installed_client_example
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/installed_client_example.sh ${CMAKE_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR} ${CMAKE_COMMAND} ${CMAKE_CXX_COMPILER})
set_tests_properties(installed_client_example PROPERTIES TIMEOUT 600 RESOURCE_LOCK cmake_install)
# --- end client ----------------------------------------------------------------------------------

# --- dashboard (server/ui/, the export formats) -------------------------------------------------
# The export formats byte for byte: trace and history CSV, the gains as C header and Structured Text.
ehatune_add_test(test_dashboard_exports test_dashboard_exports.cpp LIBS ehatune::wire)
# The page and assets as built (ETag, 304), GET /v1/spec/default, ?format= on result and history.
ehatune_add_test(test_dashboard_server test_dashboard_server.cpp
                 LIBS ehatune::server ehatune::wire PkgConfig::HTTPLIB)
target_compile_definitions(test_dashboard_server PRIVATE EHATUNE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           EHATUNE_CHARTJS="${EHATUNE_CHARTJS}")
# The dashboard in headless Debian Chromium against the real `ehatune serve` (playwright-core from
# tests/browser/package-lock.json, which deploy/test.sh installs here with `npm ci`; about 20 s).
configure_file(browser/package.json browser/package.json COPYONLY)
configure_file(browser/package-lock.json browser/package-lock.json COPYONLY)
add_test(NAME test_dashboard_browser
         COMMAND node ${CMAKE_CURRENT_SOURCE_DIR}/browser/dashboard.test.mjs
                 --binary $<TARGET_FILE:ehatune>
                 --modules ${CMAKE_CURRENT_BINARY_DIR}/browser/node_modules
                 --artifacts ${CMAKE_CURRENT_BINARY_DIR}/browser/artifacts)
set_tests_properties(test_dashboard_browser PROPERTIES TIMEOUT 180 LABELS browser COST 50)
# --- end dashboard -------------------------------------------------------------------------------

# --- replicas (PostgreSQL job store, leases, fail-over) -----------------------------------------
# Each program starts a real PostgreSQL 15 (tests/postgres_test_support.hpp) once for all its
# cases, hence one CTest test per program.
ehatune_add_test(test_postgres_job_store test_postgres_job_store.cpp
                 LIBS ehatune::server PkgConfig::LIBPQ SINGLE_PROCESS)
target_include_directories(test_postgres_job_store PRIVATE ${PROJECT_SOURCE_DIR}/server/src)
set_tests_properties(test_postgres_job_store PROPERTIES LABELS postgres TIMEOUT 300)
# Real `ehatune serve` replicas on one database: SIGKILL, SIGSTOP, the database restarted, a
# network partition (ip netns, as root).
ehatune_add_test(test_postgres_replicas test_postgres_replicas.cpp
                 LIBS ehatune::server ehatune::wire PkgConfig::LIBPQ PkgConfig::HTTPLIB
                 SINGLE_PROCESS)
target_include_directories(test_postgres_replicas PRIVATE ${PROJECT_SOURCE_DIR}/server/src)
target_compile_definitions(test_postgres_replicas PRIVATE EHATUNE_BINARY="$<TARGET_FILE:ehatune>")
add_dependencies(test_postgres_replicas ehatune)
set_tests_properties(test_postgres_replicas PROPERTIES LABELS postgres TIMEOUT 400 COST 90)
# deploy/k8s/ against the Kubernetes API schemas (npm kubernetes-models, from
# tests/k8s/package-lock.json, which deploy/test.sh installs here with `npm ci`), deploy/compose.yaml
# against it, and the ConfigMap's config file through `ehatune serve --print-config`; about 1 s.
configure_file(k8s/package.json k8s/package.json COPYONLY)
configure_file(k8s/package-lock.json k8s/package-lock.json COPYONLY)
add_test(NAME test_deploy_manifests
         COMMAND node ${CMAKE_CURRENT_SOURCE_DIR}/k8s/validate_manifests.mjs
                 ${CMAKE_CURRENT_BINARY_DIR}/k8s/node_modules ${PROJECT_SOURCE_DIR}/deploy
                 $<TARGET_FILE:ehatune>)
set_tests_properties(test_deploy_manifests PROPERTIES TIMEOUT 60 LABELS deploy)
# --- end replicas --------------------------------------------------------------------------------

# The long tests start first (ctest runs the highest COST first), so that they overlap the many
# short ones instead of running alone at the end.
set_tests_properties(test_store_load test_server_paper_job test_cli_remote_paper
                     test_paper_experiment test_crash_resume PROPERTIES COST 100)
