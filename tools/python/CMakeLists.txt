# The Python module `flexvo` (pybind11), built into ${PROJECT_BINARY_DIR}/python and installed
# into FLEXVO_PYTHON_INSTALL_DIR. Only included when Python's headers and pybind11 were found.
# NO_EXTRAS: no link-time optimisation (the flexvo libraries it links are not LTO objects, and
# GCC's serial LTRANS warning would break the warning-free build) and no stripping.
pybind11_add_module(flexvo_python MODULE NO_EXTRAS flexvo_module.cpp)
set_target_properties(flexvo_python PROPERTIES OUTPUT_NAME flexvo
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
target_link_libraries(flexvo_python PRIVATE flexvo flexvo_io flexvo_eval)
install(TARGETS flexvo_python LIBRARY DESTINATION ${FLEXVO_PYTHON_INSTALL_DIR})
