# cmake --install BUILD --prefix P: graphrun, libmxr_runtime.so and libmxr_nodes.so, the
# public headers under include/mxr, the graph schema and shipped graphs under share/mxr,
# a CMake package (find_package(mxr CONFIG): mxr::runtime, mxr::nodes) and mxr.pc.
include(CMakePackageConfigHelpers)

set(MXR_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/mxr)
set(MXR_INCLUDE_DIR ${CMAKE_INSTALL_INCLUDEDIR}/mxr)

# The plugin ABI version (runtime/plugin.hpp) is the libraries' SOVERSION (libmxr_runtime.so.N).
file(STRINGS runtime/plugin.hpp abi_line REGEX "^#define MXR_ABI_VERSION [0-9]+$")
string(REGEX MATCH "[0-9]+$" MXR_ABI_VERSION "${abi_line}")
set_target_properties(mxr_runtime mxr_nodes PROPERTIES SOVERSION ${MXR_ABI_VERSION})

set_target_properties(mxr_runtime PROPERTIES EXPORT_NAME runtime)
set_target_properties(mxr_nodes PROPERTIES EXPORT_NAME nodes INSTALL_RPATH "$ORIGIN")
file(RELATIVE_PATH bin_to_lib /${CMAKE_INSTALL_BINDIR} /${CMAKE_INSTALL_LIBDIR})
set_target_properties(graphrun PROPERTIES INSTALL_RPATH "$ORIGIN/${bin_to_lib}")
add_library(mxr::runtime ALIAS mxr_runtime)
add_library(mxr::nodes ALIAS mxr_nodes)

# Headers keep their repository paths ("runtime/node.hpp") under include/mxr, which is on
# the include path, as is include/ itself, so users may write <mxr/runtime/node.hpp>.
target_include_directories(mxr_runtime PUBLIC $<INSTALL_INTERFACE:${MXR_INCLUDE_DIR}>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
install(DIRECTORY runtime nodes DESTINATION ${MXR_INCLUDE_DIR} FILES_MATCHING PATTERN "*.hpp")

install(TARGETS mxr_runtime mxr_nodes EXPORT mxrTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS graphrun RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(EXPORT mxrTargets NAMESPACE mxr:: DESTINATION ${MXR_CMAKE_DIR})
configure_package_config_file(cmake/mxrConfig.cmake.in ${CMAKE_BINARY_DIR}/mxrConfig.cmake
                              INSTALL_DESTINATION ${MXR_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_BINARY_DIR}/mxrConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/mxrConfig.cmake ${CMAKE_BINARY_DIR}/mxrConfigVersion.cmake
        DESTINATION ${MXR_CMAKE_DIR})

# pkg-config: prefix relative to the .pc file, so a prefix can be moved.
file(RELATIVE_PATH pc_to_prefix /prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig /prefix)
string(REGEX REPLACE "/$" "" pc_to_prefix "${pc_to_prefix}")
configure_file(cmake/mxr.pc.in ${CMAKE_BINARY_DIR}/mxr.pc @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/mxr.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

# Graph files name their schema as ../schemas/graph.schema.json.
install(DIRECTORY graphs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/mxr/graphs)
install(FILES schemas/graph.schema.json DESTINATION ${CMAKE_INSTALL_DATADIR}/mxr/schemas)
