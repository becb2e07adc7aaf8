# ehatune::cli — the subcommands of the `ehatune` executable on CLI11; main.cpp only dispatches.
find_package(CLI11 2.1 REQUIRED CONFIG)

# `ehatune --version`: the project version, and the git revision when built from a checkout. The
# script runs at every build and rewrites version.cpp only when the text changes; from a tarball
# (no .git) it writes the version alone.
set(EHATUNE_VERSION_CPP ${CMAKE_CURRENT_BINARY_DIR}/version.cpp)
add_custom_target(ehatune_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DVERSION=${PROJECT_VERSION}
          -DOUTPUT=${EHATUNE_VERSION_CPP} -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${EHATUNE_VERSION_CPP}
  COMMENT "ehatune version"
  VERBATIM)

add_library(ehatune_cli
  src/arguments.cpp
  src/command_line.cpp
  src/completion.cpp
  src/identify_inputs.cpp
  src/paper_command.cpp
  src/paper_report.cpp
  src/progress.cpp
  src/remote.cpp
  src/remote_commands.cpp
  src/serve_command.cpp
  src/spec_input.cpp
  src/tune_commands.cpp
  ${EHATUNE_VERSION_CPP}
)
add_dependencies(ehatune_cli ehatune_version)
add_library(ehatune::cli ALIAS ehatune_cli)
target_include_directories(ehatune_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                           PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(ehatune_cli PUBLIC ehatune::core ehatune::wire
                      PRIVATE ehatune::server ehatune::client CLI11::CLI11 ehatune_warnings)

add_executable(ehatune src/main.cpp)
target_link_libraries(ehatune PRIVATE ehatune::cli ehatune_warnings)
include(GNUInstallDirs)
install(TARGETS ehatune RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Shell completion, generated from the command table by the built binary (so it completes what
# the parser accepts) and installed where bash-completion and zsh look for it.
set(EHATUNE_BASH_COMPLETION ${CMAKE_CURRENT_BINARY_DIR}/completion/ehatune)
set(EHATUNE_ZSH_COMPLETION ${CMAKE_CURRENT_BINARY_DIR}/completion/_ehatune)
add_custom_command(
  OUTPUT ${EHATUNE_BASH_COMPLETION} ${EHATUNE_ZSH_COMPLETION}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/completion
  COMMAND ehatune completion bash --file ${EHATUNE_BASH_COMPLETION}
  COMMAND ehatune completion zsh --file ${EHATUNE_ZSH_COMPLETION}
  DEPENDS ehatune
  COMMENT "ehatune shell completion"
  VERBATIM)
add_custom_target(ehatune_completion ALL
                  DEPENDS ${EHATUNE_BASH_COMPLETION} ${EHATUNE_ZSH_COMPLETION})
install(FILES ${EHATUNE_BASH_COMPLETION}
        DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions)
install(FILES ${EHATUNE_ZSH_COMPLETION} DESTINATION ${CMAKE_INSTALL_DATADIR}/zsh/site-functions)
