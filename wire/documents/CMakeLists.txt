# ehatune::wire_documents — the core-free part of the wire layer: the documents as plain values,
# every document's reader, the writers of the job/progress/error documents and the enum name
# tables. nlohmann-json only, so that the client (and the installed package) needs no engine.
# A target of its own beside ehatune::wire (README.md "Layout"): ehatune::wire links the core.
add_library(ehatune_wire_documents src/documents.cpp src/json_text.cpp)
add_library(ehatune::wire_documents ALIAS ehatune_wire_documents)
target_include_directories(ehatune_wire_documents PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(ehatune_wire_documents PUBLIC nlohmann_json::nlohmann_json
                      PRIVATE ehatune_warnings)
set_target_properties(ehatune_wire_documents PROPERTIES POSITION_INDEPENDENT_CODE ON
                      EXPORT_NAME wire_documents)

# Installed with the client (client/CMakeLists.txt writes the `ehatune` CMake package).
include(GNUInstallDirs)
install(TARGETS ehatune_wire_documents EXPORT ehatuneTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
