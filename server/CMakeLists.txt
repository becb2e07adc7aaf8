# ehatune::server — the tuning service: the HTTP/JSON API (cpp-httplib) over a job manager that
# runs jobs on one oneTBB pool. cpp-httplib and TBB are private: no public header includes them.
find_package(PkgConfig REQUIRED)
# cpp-httplib ships no CMake config; GLOBAL so the tests can link its client too.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
# The durable job store (Debian: libsqlite3-dev).
find_package(SQLite3 REQUIRED)

# The OpenAPI document is a JSON file, compiled in as a string (re-configured when it changes).
set(EHATUNE_OPENAPI_FILE ${CMAKE_CURRENT_SOURCE_DIR}/openapi.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${EHATUNE_OPENAPI_FILE})
file(READ ${EHATUNE_OPENAPI_FILE} EHATUNE_OPENAPI_JSON)
configure_file(src/openapi_document.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/openapi_document.cpp @ONLY)

add_library(ehatune_server
  src/access_log.cpp
  src/api.cpp
  src/auth.cpp
  src/config.cpp
  src/config_file.cpp
  src/http_metrics.cpp
  src/job_json.cpp
  src/job_manager.cpp
  src/job_record.cpp
  src/memory_job_store.cpp
  src/routes.cpp
  src/serve.cpp
  src/service.cpp
  src/sqlite.cpp
  src/sqlite_job_store.cpp
  src/sqlite_schema.cpp
  src/store_health.cpp
  src/sync_runner.cpp
  src/timestamp.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/openapi_document.cpp
)
add_library(ehatune::server ALIAS ehatune_server)
target_include_directories(ehatune_server
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(ehatune_server
  PUBLIC ehatune::core ehatune::wire nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE PkgConfig::HTTPLIB TBB::tbb SQLite::SQLite3 ehatune_warnings)
