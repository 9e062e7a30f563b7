# `cmake --install build --prefix P` (python/README.md "CMake package"): the libraries
# (static, position-independent), the public headers (P/include/testbed), the `testbed`
# executable, the assets (P/share/testbed/assets) and P/lib/cmake/testbed/testbedConfig.cmake
# exporting testbed::core, ::models, ::scenes, ::sim, ::detectors, ::eval, ::loop, the
# executable testbed::testbed and testbed::plugin (what an out-of-tree detector plug-in
# links: headers and header-only dependencies only; detectors/plugin.h says why).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

add_library(testbed_plugin INTERFACE)
target_include_directories(testbed_plugin INTERFACE $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/testbed>)
target_link_libraries(testbed_plugin INTERFACE Eigen3::Eigen nlohmann_json::nlohmann_json opencv_core)

set(testbed_libraries core models scenes sim detectors eval loop plugin)
foreach(lib ${testbed_libraries})
  set_target_properties(testbed_${lib} PROPERTIES EXPORT_NAME ${lib})
endforeach()
list(TRANSFORM testbed_libraries PREPEND testbed_ OUTPUT_VARIABLE testbed_library_targets)
install(TARGETS ${testbed_library_targets} testbed EXPORT testbedTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(EXPORT testbedTargets NAMESPACE testbed:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/testbed)

foreach(dir core models scenes sim detectors eval tools)
  install(DIRECTORY ${CMAKE_SOURCE_DIR}/${dir} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/testbed
          FILES_MATCHING PATTERN "*.h" PATTERN "dev" EXCLUDE PATTERN "cluster" EXCLUDE)
endforeach()
install(DIRECTORY ${CMAKE_SOURCE_DIR}/assets/ DESTINATION ${CMAKE_INSTALL_DATADIR}/testbed/assets)

configure_package_config_file(${CMAKE_SOURCE_DIR}/cmake/testbedConfig.cmake.in
                              ${CMAKE_BINARY_DIR}/testbedConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/testbed
                              PATH_VARS CMAKE_INSTALL_DATADIR)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/testbedConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/testbedConfig.cmake ${CMAKE_BINARY_DIR}/testbedConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/testbed)
