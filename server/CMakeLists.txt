# ehatune::server — the tuning service: the HTTP/JSON API (cpp-httplib) over a job manager that
# runs jobs on one oneTBB pool. cpp-httplib and TBB are private: no public header includes them.
find_package(PkgConfig REQUIRED)
# cpp-httplib ships no CMake config; GLOBAL so the tests can link its client too.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
# The durable job store (Debian: libsqlite3-dev).
find_package(SQLite3 REQUIRED)
# TLS of the HTTP front (the OpenSSL Debian's cpp-httplib is built with; libssl-dev).
find_package(OpenSSL REQUIRED)
# The ETags' content hash (Debian: libxxhash-dev), used header-only: nothing to link or install.
find_path(EHATUNE_XXHASH_INCLUDE xxhash.h REQUIRED DOC "xxHash header (Debian: libxxhash-dev)")
# The job store replicas share (Debian: libpq-dev).
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET GLOBAL libpq)

# The OpenAPI document is a JSON file, compiled in as a string (re-configured when it changes).
set(EHATUNE_OPENAPI_FILE ${CMAKE_CURRENT_SOURCE_DIR}/openapi.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${EHATUNE_OPENAPI_FILE})
file(READ ${EHATUNE_OPENAPI_FILE} EHATUNE_OPENAPI_JSON)
configure_file(src/openapi_document.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/openapi_document.cpp @ONLY)

# The dashboard (server/ui/ and Debian's Chart.js, libjs-chart.js) compiled in as byte arrays at
# build time: the installed service and the Docker image need no files or network for it.
find_file(EHATUNE_CHARTJS chart.min.js PATHS /usr/share/javascript/chart.js NO_DEFAULT_PATH
          REQUIRED DOC "Chart.js 3 UMD build (Debian: libjs-chart.js)")
set(EHATUNE_UI_DIR ${CMAKE_CURRENT_SOURCE_DIR}/ui)
set(EHATUNE_UI_ASSETS
  /=${EHATUNE_UI_DIR}/index.html
  /ui/app.js=${EHATUNE_UI_DIR}/app.js
  /ui/api.js=${EHATUNE_UI_DIR}/api.js
  /ui/charts.js=${EHATUNE_UI_DIR}/charts.js
  /ui/style.css=${EHATUNE_UI_DIR}/style.css
  /ui/favicon.svg=${EHATUNE_UI_DIR}/favicon.svg
  /ui/chart.min.js=${EHATUNE_CHARTJS})
set(EHATUNE_UI_FILES ${EHATUNE_UI_ASSETS})
list(TRANSFORM EHATUNE_UI_FILES REPLACE "^[^=]*=" "")
list(JOIN EHATUNE_UI_ASSETS "^" EHATUNE_UI_ASSET_ARG)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/ui_assets.cpp
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/ui_assets.cpp
          "-DASSETS=${EHATUNE_UI_ASSET_ARG}" -P ${EHATUNE_UI_DIR}/embed_assets.cmake
  DEPENDS ${EHATUNE_UI_FILES} ${EHATUNE_UI_DIR}/embed_assets.cmake
  COMMENT "Embedding the dashboard (server/ui/, Chart.js)"
  VERBATIM)

add_library(ehatune_server
  src/access_log.cpp
  src/api.cpp
  src/auth.cpp
  src/config.cpp
  src/config_file.cpp
  src/connection_poller.cpp
  src/connection_stream.cpp
  src/connection_threads.cpp
  src/http_front.cpp
  src/http_metrics.cpp
  src/job_json.cpp
  src/job_leases.cpp
  src/job_manager.cpp
  src/job_record.cpp
  src/memory_job_store.cpp
  src/postgres_connection.cpp
  src/postgres_job_store.cpp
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
  ${CMAKE_CURRENT_BINARY_DIR}/ui_assets.cpp
)
add_library(ehatune::server ALIAS ehatune_server)
target_include_directories(ehatune_server
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${EHATUNE_XXHASH_INCLUDE})
target_link_libraries(ehatune_server
  PUBLIC ehatune::core ehatune::wire nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE PkgConfig::HTTPLIB TBB::tbb SQLite::SQLite3 PkgConfig::LIBPQ OpenSSL::SSL
  ehatune_warnings)
