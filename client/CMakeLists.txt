# ehatune::client — the C++ client of the tuning service, over cpp-httplib; and ehatune::c, its
# C interface (extern "C", JSON strings) as a shared library for MATLAB, Python ctypes, LabVIEW.
# Both are installed with the core-free documents (ehatune::wire_documents), without the engine,
# as the CMake package `ehatune` (it needs nlohmann-json and cpp-httplib only):
#   find_package(ehatune REQUIRED)  target_link_libraries(tool PRIVATE ehatune::client)
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
find_package(PkgConfig REQUIRED)
if(NOT TARGET PkgConfig::HTTPLIB)
  pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
endif()

add_library(ehatune_client
  src/client.cpp
  src/sse.cpp
)
add_library(ehatune::client ALIAS ehatune_client)
target_include_directories(ehatune_client PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# httplib is private: no public header includes it.
target_link_libraries(ehatune_client PUBLIC ehatune::wire_documents
                      PRIVATE PkgConfig::HTTPLIB Threads::Threads ehatune_warnings)
set_target_properties(ehatune_client PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME client)

add_library(ehatune_c SHARED src/c_api.cpp)
add_library(ehatune::c ALIAS ehatune_c)
target_include_directories(ehatune_c PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(ehatune_c PRIVATE ehatune::client ehatune_warnings)
# Only the ehatune_* C functions are exported; the static C++ libraries inside stay hidden.
target_link_options(ehatune_c PRIVATE "LINKER:--exclude-libs,ALL")
set_target_properties(ehatune_c PROPERTIES
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR} EXPORT_NAME c)

# --- installation: headers, libraries and the `ehatune` CMake package -------------------------
install(TARGETS ehatune_client ehatune_c EXPORT ehatuneTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# The static libraries name ehatune_warnings as a link-only dependency; it carries no options
# outside the build tree ($<BUILD_INTERFACE:...> in the top-level CMakeLists.txt).
set_target_properties(ehatune_warnings PROPERTIES EXPORT_NAME warnings)
install(TARGETS ehatune_warnings EXPORT ehatuneTargets)

set(EHATUNE_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/ehatune)
install(EXPORT ehatuneTargets NAMESPACE ehatune:: DESTINATION ${EHATUNE_CMAKE_DIR})
configure_package_config_file(cmake/ehatuneConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/ehatuneConfig.cmake INSTALL_DESTINATION ${EHATUNE_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/ehatuneConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/ehatuneConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/ehatuneConfigVersion.cmake
        DESTINATION ${EHATUNE_CMAKE_DIR})
