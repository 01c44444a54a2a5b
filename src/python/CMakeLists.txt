# Python bindings: the package `prenav` (src/python/prenav/: __init__.py, the stubs, py.typed)
# with the extension prenav._prenav.
#  - The project's build: build/python/prenav/, against Debian's pybind11-dev and the Debian
#    interpreter that python3-numpy serves (PYTHONPATH=build/python; NumPy 1 only before
#    pybind11 2.12, which the module checks at import).
#  - A wheel (pyproject.toml, scikit-build-core sets SKBUILD): the interpreter and pybind11 of
#    the build environment (pybind11 >= 2.12 from PyPI: NumPy 1 and 2), installed with the
#    presets, shaders and models as the component `python` (prenav/, prenav/share/prenav/).
if(SKBUILD)
  find_package(Python3 COMPONENTS Interpreter Development.Module REQUIRED)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.12 CONFIG REQUIRED)
else()
  find_package(Python3 COMPONENTS Interpreter Development.Module REQUIRED)  # (top level)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG REQUIRED)
endif()
set(PRENAV_PYTHON_PACKAGE_FILES __init__.py _prenav.pyi py.typed)
pybind11_add_module(prenav_python NO_EXTRAS prenav_python.cpp truth_rig.cpp)
set_target_properties(prenav_python PROPERTIES OUTPUT_NAME _prenav
                      LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python/prenav)
target_link_libraries(prenav_python PRIVATE prenav::prenav prenav_warnings
                      nlohmann_json::nlohmann_json)
# GCC 12 warns of maybe-uninitialized Eigen storage inside pybind11's Eigen casters (a false
# positive of the inlined cast; the values are assigned before use).
target_compile_options(prenav_python PRIVATE -Wno-maybe-uninitialized)
target_compile_definitions(prenav_python PRIVATE PRENAV_VERSION="${PROJECT_VERSION}")
# The package's Python files beside the extension (re-copied when one changes).
foreach(f ${PRENAV_PYTHON_PACKAGE_FILES})
  configure_file(prenav/${f} ${PROJECT_BINARY_DIR}/python/prenav/${f} COPYONLY)
endforeach()
set(PRENAV_PYTHON_DIR ${PROJECT_BINARY_DIR}/python PARENT_SCOPE)
set(PRENAV_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} PARENT_SCOPE)

if(SKBUILD)
  # io::installed_data_dirs() looks in <extension dir>/share/prenav.
  install(TARGETS prenav_python LIBRARY DESTINATION prenav COMPONENT python)
  list(TRANSFORM PRENAV_PYTHON_PACKAGE_FILES PREPEND prenav/)
  install(FILES ${PRENAV_PYTHON_PACKAGE_FILES} DESTINATION prenav COMPONENT python)
  foreach(d config shaders assets)
    install(DIRECTORY ${PROJECT_SOURCE_DIR}/${d}/ DESTINATION prenav/share/prenav/${d}
            COMPONENT python)
  endforeach()
endif()
