# Python bindings: the module `prenav` in build/python (pybind11 from Debian's pybind11-dev,
# built with the Debian interpreter that python3-numpy serves).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module REQUIRED)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 CONFIG REQUIRED)
pybind11_add_module(prenav_python NO_EXTRAS prenav_python.cpp)
set_target_properties(prenav_python PROPERTIES OUTPUT_NAME prenav
                      LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
target_link_libraries(prenav_python PRIVATE prenav::prenav prenav_warnings
                      nlohmann_json::nlohmann_json)
# GCC 12 warns of maybe-uninitialized Eigen storage inside pybind11's Eigen casters (a false
# positive of the inlined cast; the values are assigned before use).
target_compile_options(prenav_python PRIVATE -Wno-maybe-uninitialized)
target_compile_definitions(prenav_python PRIVATE PRENAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  PRENAV_CONFIG_INSTALL_DIR="${CMAKE_INSTALL_FULL_DATADIR}/prenav/config")
set(PRENAV_PYTHON_DIR ${PROJECT_BINARY_DIR}/python PARENT_SCOPE)
set(PRENAV_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} PARENT_SCOPE)
