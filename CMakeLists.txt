cmake_minimum_required(VERSION 3.25)
project(prenav VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Vision-aided relative navigation by predictive rendering")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

# Warnings are errors in CI (CI=true in the environment) and opt-in elsewhere.
if(DEFINED ENV{CI} AND "$ENV{CI}" STREQUAL "true")
  set(prenav_werror_default ON)
else()
  set(prenav_werror_default OFF)
endif()
option(PRENAV_WERROR "Treat compiler warnings as errors" ${prenav_werror_default})
option(PRENAV_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PRENAV_BUILD_BENCHMARKS "Build the Google Benchmark targets" ON)
option(PRENAV_BUILD_APPS "Build the applications" ON)
# Shared by default: the installed libprenav.so finds its presets and shaders beside itself
# (io/data_paths.hpp), wherever the prefix is moved; -DBUILD_SHARED_LIBS=OFF builds the static
# library (the Python wheel links it into its extension, which then finds them the same way).
option(BUILD_SHARED_LIBS "Build libprenav as a shared library" ON)
option(PRENAV_BUILD_PYTHON "Build the Python bindings (pybind11)" ON)
option(PRENAV_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(PRENAV_FUZZ "Build the libFuzzer targets of test/fuzz (clang; implies PRENAV_SANITIZE)" OFF)
if(PRENAV_SANITIZE OR PRENAV_FUZZ)
  # Every target, the library included: a report in library code is what the tests are for.
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()
if(PRENAV_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

include(GNUInstallDirs)
# Installed programs find the installed libprenav.so relative to themselves (a movable prefix).
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(fmt REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d videoio)
find_package(assimp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(EPOXY REQUIRED IMPORTED_TARGET epoxy)
pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)

add_library(prenav_warnings INTERFACE)
target_compile_options(prenav_warnings INTERFACE -Wall -Wextra -Wpedantic
                       $<$<BOOL:${PRENAV_WERROR}>:-Werror>)

# Shaders are installed with the library; the build tree copy lets tests and apps run
# uninstalled. Run-time lookup order is documented in render/shader_paths.hpp.
set(PRENAV_SHADER_BUILD_DIR ${PROJECT_BINARY_DIR}/share/prenav/shaders)
set(PRENAV_SHADER_INSTALL_DIR ${CMAKE_INSTALL_FULL_DATADIR}/prenav/shaders)
set(PRENAV_CONFIG_SOURCE_DIR ${PROJECT_SOURCE_DIR}/config)
set(PRENAV_ASSET_SOURCE_DIR ${PROJECT_SOURCE_DIR}/assets)

add_subdirectory(src)
# The interpreter of the bindings and of the Python tests: Debian's, which python3-numpy
# serves, unless one is named (-DPython3_EXECUTABLE) or a wheel's build environment sets it.
if(NOT SKBUILD AND NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
# The bindings load into an uninstrumented interpreter: not in sanitizer and fuzzer builds.
if(PRENAV_BUILD_PYTHON AND NOT PRENAV_SANITIZE AND NOT PRENAV_FUZZ)
  add_subdirectory(src/python)
endif()
if(PRENAV_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(PRENAV_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test)
endif()
if(PRENAV_FUZZ)
  add_subdirectory(test/fuzz)
endif()

# ---- install and export -------------------------------------------------------------
include(CMakePackageConfigHelpers)
install(DIRECTORY include/prenav DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY shaders/ DESTINATION ${CMAKE_INSTALL_DATADIR}/prenav/shaders OPTIONAL)
install(DIRECTORY config/ DESTINATION ${CMAKE_INSTALL_DATADIR}/prenav/config)
install(DIRECTORY assets/ DESTINATION ${CMAKE_INSTALL_DATADIR}/prenav/assets OPTIONAL)
install(TARGETS prenav EXPORT prenavTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT prenavTargets NAMESPACE prenav::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/prenav)
configure_package_config_file(cmake/prenavConfig.cmake.in
  ${PROJECT_BINARY_DIR}/prenavConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/prenav)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/prenavConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/prenavConfig.cmake
              ${PROJECT_BINARY_DIR}/prenavConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/prenav)
