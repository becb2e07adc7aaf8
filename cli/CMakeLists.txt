# ehatune::cli — the subcommands of the `ehatune` executable; main.cpp only dispatches to them.
add_library(ehatune_cli
  src/arguments.cpp
  src/command_line.cpp
  src/paper_command.cpp
  src/paper_report.cpp
  src/progress.cpp
  src/remote.cpp
  src/remote_commands.cpp
  src/serve_command.cpp
  src/spec_input.cpp
  src/tune_commands.cpp
)
add_library(ehatune::cli ALIAS ehatune_cli)
target_include_directories(ehatune_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ehatune_cli PUBLIC ehatune::core ehatune::wire
                      PRIVATE ehatune::server ehatune::client ehatune_warnings)

add_executable(ehatune src/main.cpp)
target_link_libraries(ehatune PRIVATE ehatune::cli ehatune_warnings)
include(GNUInstallDirs)
install(TARGETS ehatune RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
