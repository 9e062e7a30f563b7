# python: the `testbed` Python module (pybind11; python/README.md). Built only when
# pybind11 and the Python 3 headers are found (the top-level CMakeLists.txt decides):
# build/python/ is an importable package folder (PYTHONPATH=build/python), and
# `cmake --install` puts the package under lib/python3/dist-packages (TESTBED_PYTHON_INSTALL_DIR).
# NO_EXTRAS: no -flto (GCC LTO objects do not link with lld) and no strip.
pybind11_add_module(testbed_python MODULE NO_EXTRAS testbed_py.cc)
set_target_properties(testbed_python PROPERTIES
  OUTPUT_NAME _testbed
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/testbed)
target_include_directories(testbed_python PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(testbed_python PRIVATE testbed_loop testbed_eval testbed_sim testbed_scenes
                      testbed_models testbed_core nlohmann_json::nlohmann_json opencv_core)

# The pure-Python part of the package, copied beside the extension.
set(TESTBED_PY_FILES testbed/__init__.py testbed/torch_data.py)
foreach(f ${TESTBED_PY_FILES})
  configure_file(${f} ${CMAKE_CURRENT_BINARY_DIR}/${f} COPYONLY)
endforeach()

set(TESTBED_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING
    "where `cmake --install` puts the testbed Python package (relative to the prefix)")
install(TARGETS testbed_python LIBRARY DESTINATION ${TESTBED_PYTHON_INSTALL_DIR}/testbed COMPONENT python)
install(FILES ${TESTBED_PY_FILES} DESTINATION ${TESTBED_PYTHON_INSTALL_DIR}/testbed COMPONENT python)
include(GNUInstallDirs)
# The installed package finds the installed assets (PREFIX/share/testbed/assets, cmake/install.cmake)
# by a path relative to itself, so a prefix chosen at install time (--prefix) works.
file(RELATIVE_PATH TESTBED_PY_ASSETS_RELATIVE /prefix/${TESTBED_PYTHON_INSTALL_DIR}/testbed
     /prefix/${CMAKE_INSTALL_DATADIR}/testbed/assets)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/install/_installed.py
     "# Written by python/CMakeLists.txt for `cmake --install`: the assets relative to this package.\n"
     "ASSETS_RELATIVE = \"${TESTBED_PY_ASSETS_RELATIVE}\"\n")
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/install/_installed.py
        DESTINATION ${TESTBED_PYTHON_INSTALL_DIR}/testbed COMPONENT python)

# Tests: pytest (Debian's python3-pytest) under ctest, with the build tree on PYTHONPATH.
if(TESTBED_BUILD_TESTS)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import pytest, numpy"
                  RESULT_VARIABLE TESTBED_PYTEST_MISSING OUTPUT_QUIET ERROR_QUIET)
  if(TESTBED_PYTEST_MISSING)
    message(STATUS "python: pytest or numpy missing for ${Python3_EXECUTABLE}: Python tests skipped")
  else()
    set(py_env PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR} PYTHONDONTWRITEBYTECODE=1 TESTBED_BIN=$<TARGET_FILE:testbed>
               TESTBED_SOURCE_DIR=${CMAKE_SOURCE_DIR})
    foreach(t module torch_data)
      add_test(NAME python.${t}
               COMMAND ${CMAKE_COMMAND} -E env ${py_env}
                       ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                       ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_${t}.py)
    endforeach()
    # The training-loop example stays runnable (2 steps in the main process).
    add_test(NAME python.train_loop_example
             COMMAND ${CMAKE_COMMAND} -E env ${py_env} ${Python3_EXECUTABLE}
                     ${CMAKE_CURRENT_SOURCE_DIR}/examples/train_loop.py --steps 2 --batch 2 --workers 0)
  endif()
endif()
