# test/ mirrors src/: test/<stage>/<name>_test.cpp becomes the executable <stage>_<name>_test,
# registered with ctest test by test. test/bench/*.cpp are Google Benchmark targets, built
# but never run by ctest (timings belong in README, not in assertions).
find_package(GTest REQUIRED)
include(GoogleTest)

set(PRENAV_TEST_STAGES geo io ins dynamics filter render vision update nav eval replay sim viz apps)
foreach(stage IN LISTS PRENAV_TEST_STAGES)
  file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${stage}/*_test.cpp)
  foreach(test_source IN LISTS tests)
    get_filename_component(name ${test_source} NAME_WE)
    set(target ${stage}_${name})
    add_executable(${target} ${test_source})
    target_link_libraries(${target} PRIVATE prenav::prenav prenav_warnings GTest::gtest_main
                          fmt::fmt nlohmann_json::nlohmann_json)
    target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(${target} PRIVATE
      PRENAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      PRENAV_BINARY_DIR="${PROJECT_BINARY_DIR}"
      PRENAV_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
    gtest_discover_tests(${target} DISCOVERY_MODE PRE_TEST TEST_PREFIX "${target}."
                         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                         PROPERTIES TIMEOUT 900)
  endforeach()
endforeach()

# Outside projects, in C, in C++ and C-only, build against the installed and moved package
# and replay a recorded run through it: their solutions must agree; README's C snippet
# compiles (test/consumer/run_consumer.cmake).
add_test(NAME consumer_find_package
  COMMAND ${CMAKE_COMMAND}
    -DPRENAV_BINARY_DIR=${PROJECT_BINARY_DIR}
    -DPRENAV_SOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${PROJECT_BINARY_DIR}/consumer_test
    -DPRENAV_SIM=$<TARGET_FILE:prenav_sim>
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
set_tests_properties(consumer_find_package PROPERTIES TIMEOUT 900)

# The closed loop's controller, phase logic, metrics and scenario keys (issue 22): Debian's
# python3 with NumPy and PyYAML; no flight dynamics model (jsbsim) is imported.
# Builds without the bindings (the sanitizer build, PRENAV_BUILD_PYTHON=OFF) find the
# interpreter here: an empty COMMAND would run the script itself, which is not executable.
if(NOT PRENAV_PYTHON_EXECUTABLE)
  find_package(Python3 COMPONENTS Interpreter REQUIRED)  # the top level's choice
  set(PRENAV_PYTHON_EXECUTABLE ${Python3_EXECUTABLE})
endif()
add_test(NAME closed_loop_pieces
  COMMAND ${PRENAV_PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/closed_loop/test_closed_loop.py)
set_tests_properties(closed_loop_pieces PROPERTIES TIMEOUT 120)

# The Python bindings, driven from Python (test/python/test_prenav.py, unittest).
if(TARGET prenav_python)
  add_test(NAME python_bindings
    COMMAND ${PRENAV_PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/python/test_prenav.py -v
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(python_bindings PROPERTIES TIMEOUT 900
    ENVIRONMENT "PYTHONPATH=${PRENAV_PYTHON_DIR};PRENAV_TEST_OUTPUT=${PROJECT_BINARY_DIR}/test_output/python")
endif()

# The second truth generator (scripts/truth2/, test/truth2/, pytest in its own venv from
# scripts/truth2-venv.sh): its lens and frames against their definitions, and against a short
# dataset prenav_sim records (the truth read back, the tanker where prenav's frames put it).
# Without the venv it is skipped (exit 77) and says so.
add_test(NAME truth2_generator
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/truth2-test.sh $<TARGET_FILE:prenav_sim>
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(truth2_generator PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)

# README's Slurm job array on a one-node Slurm started on this machine (issue 14): about 3
# minutes and root, so only when asked for (-DPRENAV_SLURM_TEST=ON; ctest -L slurm).
option(PRENAV_SLURM_TEST "Test README's Slurm job array on a local one-node Slurm" OFF)
if(PRENAV_SLURM_TEST)
  add_test(NAME slurm_job_array
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/slurm-local-test.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(slurm_job_array PROPERTIES LABELS slurm TIMEOUT 1200)
endif()

if(PRENAV_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  file(GLOB benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
  foreach(bench_source IN LISTS benches)
    get_filename_component(name ${bench_source} NAME_WE)
    add_executable(bench_${name} ${bench_source})
    target_link_libraries(bench_${name} PRIVATE prenav::prenav prenav_warnings
                          benchmark::benchmark_main fmt::fmt)
    target_compile_definitions(bench_${name} PRIVATE PRENAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  endforeach()
endif()
