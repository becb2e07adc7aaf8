# ehatune::wire — the wire contract: the JSON job spec (parse, validate, normalise) and the JSON
# form of results. One small target that the CLI, the server and the client all link.
add_library(ehatune_wire
  src/export_formats.cpp
  src/identify_json.cpp
  src/job_spec_json.cpp
  src/result_json.cpp
  src/scenarios_json.cpp
  src/swarm_state_json.cpp
)
add_library(ehatune::wire ALIAS ehatune_wire)
target_include_directories(ehatune_wire PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(ehatune_wire PUBLIC ehatune::core nlohmann_json::nlohmann_json
                      PRIVATE ehatune_warnings)
set_target_properties(ehatune_wire PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Installed with the client (client/CMakeLists.txt writes the `ehatune` CMake package).
include(GNUInstallDirs)
set_target_properties(ehatune_wire PROPERTIES EXPORT_NAME wire)
install(TARGETS ehatune_wire EXPORT ehatuneTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
