# ehatune::spec — the wire contract: the JSON job spec (parse, validate, normalise) and the JSON
# form of results. One small target that the CLI, the server and the client all link.
add_library(ehatune_spec
  src/job_spec_json.cpp
  src/result_json.cpp
  src/swarm_state_json.cpp
)
add_library(ehatune::spec ALIAS ehatune_spec)
target_include_directories(ehatune_spec PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(ehatune_spec PUBLIC ehatune::core nlohmann_json::nlohmann_json
                      PRIVATE ehatune_warnings)
set_target_properties(ehatune_spec PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Installed with the client (client/CMakeLists.txt writes the `ehatune` CMake package).
include(GNUInstallDirs)
set_target_properties(ehatune_spec PROPERTIES EXPORT_NAME spec)
install(TARGETS ehatune_spec EXPORT ehatuneTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
