# The Python module: build/python/mxr/ (the package, python/mxr/*.py copied beside the
# extension _mxr), importable with PYTHONPATH=build/python. Debian's Python 3 and pybind11.
# /usr/bin/python3 first: another python3 on PATH may lack numpy.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG REQUIRED)

set(MXR_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/mxr)
# Debian's site folder under the prefix (/usr/local/lib/python3/dist-packages is on
# Debian's sys.path).
set(MXR_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING "Where `cmake --install` puts the mxr package")
# NO_EXTRAS: no LTO (minutes of linking on this machine for bindings that only forward).
pybind11_add_module(mxr_python NO_EXTRAS module.cpp)
set_target_properties(mxr_python PROPERTIES OUTPUT_NAME _mxr LIBRARY_OUTPUT_DIRECTORY ${MXR_PYTHON_DIR})
target_link_libraries(mxr_python PRIVATE mxr_nodes)
# Installed, the module finds libmxr_nodes.so in the prefix's lib folder.
file(RELATIVE_PATH module_to_lib /prefix/${MXR_PYTHON_INSTALL_DIR}/mxr /prefix/${CMAKE_INSTALL_LIBDIR})
set_target_properties(mxr_python PROPERTIES INSTALL_RPATH "$ORIGIN/${module_to_lib}")

file(GLOB MXR_PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mxr/*.py)
foreach(source ${MXR_PYTHON_SOURCES})
  get_filename_component(name ${source} NAME)
  configure_file(${source} ${MXR_PYTHON_DIR}/${name} COPYONLY)
endforeach()

install(TARGETS mxr_python LIBRARY DESTINATION ${MXR_PYTHON_INSTALL_DIR}/mxr)
install(FILES ${MXR_PYTHON_SOURCES} DESTINATION ${MXR_PYTHON_INSTALL_DIR}/mxr)

if(MXR_BUILD_TESTS)
  # pytest on python/tests, from the repo root (tests read graphs/ and ../shared/data).
  add_test(NAME python COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests
           WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(python PROPERTIES ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python" TIMEOUT 300 LABELS python)
endif()
