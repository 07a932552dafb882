# The Python module `autotour` (docs/python.md): the package python/autotour/ (the Python half)
# around the extension _autotour (autotour_py.cc, pybind11), which links the static libraries.
#
# Build tree: build/python/autotour/{__init__.py,_autotour.*.so}, so that
#   PYTHONPATH=build/python /usr/bin/python3 -c "import autotour"
# works. `cmake --install` puts the package into AUTOTOUR_PYTHON_INSTALL_DIR under the prefix
# (default lib/pythonX.Y/site-packages, X.Y the interpreter's version).
#
# The interpreter is Debian's /usr/bin/python3 when it exists (its numpy and pytest are the
# Debian packages; an interpreter earlier on PATH, e.g. pyenv's, may lack them), unless
# -DPython3_EXECUTABLE=... says otherwise.
if(AUTOTOUR_SANITIZE)
  message(STATUS "autotour: Python module not built under the sanitizers (the interpreter would need the "
                 "sanitizer runtime preloaded)")
  return()
endif()
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python interpreter the module is built for")
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
if(Python3_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(WARNING "autotour: no Python module: needs pybind11 and the Python 3 development files "
                  "(Debian: pybind11-dev python3-dev, scripts/install_deps.sh installs them); "
                  "-DAUTOTOUR_PYTHON=OFF silences this")
  return()
endif()
message(STATUS "autotour: Python module for ${Python3_EXECUTABLE} (${Python3_VERSION})")

set(AUTOTOUR_PYTHON_DIR ${PROJECT_BINARY_DIR}/python)
# NO_EXTRAS: no link-time optimisation of the module (the static libraries are not LTO objects,
# and the link would take minutes longer for nothing).
pybind11_add_module(_autotour MODULE NO_EXTRAS autotour_py.cc)
target_link_libraries(_autotour PRIVATE autotour_pipeline autotour_warnings)
set_target_properties(_autotour PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${AUTOTOUR_PYTHON_DIR}/autotour)
configure_file(autotour/__init__.py ${AUTOTOUR_PYTHON_DIR}/autotour/__init__.py COPYONLY)

set(AUTOTOUR_PYTHON_INSTALL_DIR
    "${CMAKE_INSTALL_LIBDIR}/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages"
    CACHE STRING "Where `cmake --install` puts the Python package autotour (relative: under the prefix)")
install(TARGETS _autotour LIBRARY DESTINATION ${AUTOTOUR_PYTHON_INSTALL_DIR}/autotour)
install(FILES autotour/__init__.py DESTINATION ${AUTOTOUR_PYTHON_INSTALL_DIR}/autotour)
# What tests/install_test.sh needs to import the installed module (shell assignments).
file(WRITE ${AUTOTOUR_PYTHON_DIR}/module.env
     "python='${Python3_EXECUTABLE}'\nsite='${AUTOTOUR_PYTHON_INSTALL_DIR}'\n")

# The tests need NumPy (the module's arrays) and pytest in that interpreter.
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy, pytest" RESULT_VARIABLE _autotour_py_test_deps
                OUTPUT_QUIET ERROR_QUIET)
if(AUTOTOUR_BUILD_TESTS AND NOT _autotour_py_test_deps EQUAL 0)
  message(WARNING "autotour: the Python tests are not registered: ${Python3_EXECUTABLE} cannot import numpy "
                  "and pytest (Debian: python3-numpy python3-pytest, scripts/install_deps.sh installs them)")
elseif(AUTOTOUR_BUILD_TESTS)
  # pytest's cache stays out of the source tree (-p no:cacheprovider).
  set(env "PYTHONPATH=${AUTOTOUR_PYTHON_DIR}" "AUTOTOUR_BINARY=$<TARGET_FILE:autotour>"
          "AUTOTOUR_SOURCE_DIR=${PROJECT_SOURCE_DIR}" "PYTHONDONTWRITEBYTECODE=1")
  add_test(NAME python_tests
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  add_test(NAME python_example
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tests/run_example.py
                   ${PROJECT_SOURCE_DIR}/examples/python/example.py)
  set_tests_properties(python_tests python_example PROPERTIES ENVIRONMENT "${env}" LABELS "python;no_asan"
                       TIMEOUT 900)
endif()
