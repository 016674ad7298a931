# The Python module mvfilter (pybind11, Debian: pybind11-dev, python3-dev). The package is laid out
# in ${PROJECT_BINARY_DIR}/python/mvfilter: the compiled _core next to the pure-Python part, so
# that PYTHONPATH=build/python imports it without an install.
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.6 CONFIG REQUIRED)

pybind11_add_module(mvfilter_python MODULE src/module.cc)
set(MVFILTER_PYTHON_DIR ${PROJECT_BINARY_DIR}/python/mvfilter)
set_target_properties(mvfilter_python PROPERTIES OUTPUT_NAME _core
                                                 LIBRARY_OUTPUT_DIRECTORY ${MVFILTER_PYTHON_DIR})
target_link_libraries(mvfilter_python PRIVATE mvfilter::mvfilter)
target_compile_options(mvfilter_python PRIVATE -Wall -Wextra)
foreach(file __init__.py __init__.pyi py.typed)
  configure_file(mvfilter/${file} ${MVFILTER_PYTHON_DIR}/${file} COPYONLY)
endforeach()
if(MVFILTER_PYTHON_INSTALL_DIR)  # set by setup.py: where the wheel's package goes
  install(TARGETS mvfilter_python LIBRARY DESTINATION ${MVFILTER_PYTHON_INSTALL_DIR})
endif()

if(MVFILTER_BUILD_TESTS)
  add_executable(mvfilter_select_reference tests/select_reference.cc)
  target_link_libraries(mvfilter_select_reference PRIVATE mvfilter::mvfilter)
  add_test(NAME python_tests
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  # RUN_SERIAL: the GIL test wants its main thread to wake while the other is inside select().
  set_tests_properties(python_tests PROPERTIES RUN_SERIAL TRUE ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;MVFILTER_SELECT_REFERENCE=$<TARGET_FILE:mvfilter_select_reference>;MVFILTER_EXAMPLES=${PROJECT_SOURCE_DIR}/examples")
endif()
