# ehatune::wire — the wire contract: the JSON job spec (parse, validate, normalise) and the JSON
# form of results, written from the engine's values. The server and the CLI link it; its
# core-free part, documents/ (ehatune::wire_documents: every document's reader, plain values),
# is what the client links.
add_subdirectory(documents)
add_library(ehatune_wire
  src/core_documents.cpp
  src/export_formats.cpp
  src/identify_json.cpp
  src/job_spec_json.cpp
  src/polish_json.cpp
  src/result_json.cpp
  src/scenarios_json.cpp
  src/swarm_state_json.cpp
)
add_library(ehatune::wire ALIAS ehatune_wire)
target_include_directories(ehatune_wire PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(ehatune_wire PUBLIC ehatune::core ehatune::wire_documents
                      nlohmann_json::nlohmann_json PRIVATE ehatune_warnings)
set_target_properties(ehatune_wire PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Not installed: the installed package is the client and wire/documents, without the engine.
