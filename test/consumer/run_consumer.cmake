# Install the build tree into a scratch prefix; record a short simulated run as a dataset;
# configure and build two consumer projects that find the installed package with
# find_package(prenav CONFIG REQUIRED) - a C program on the C API and a C++ one on the C++
# API -, replay the dataset with each, and require their solutions to agree number for number.
set(prefix ${WORK_DIR}/prefix)
file(REMOVE_RECURSE ${WORK_DIR})
function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
  endif()
  message(STATUS "${what}: ${out}")
endfunction()
run("install" ${CMAKE_COMMAND} --install ${PRENAV_BINARY_DIR} --prefix ${prefix})
run("dataset" ${PRENAV_SIM} ${CONSUMER_SOURCE_DIR}/short_scenario.yaml --no-plots
    --out ${WORK_DIR}/sim --write-dataset ${WORK_DIR}/dataset)
run("configure" ${CMAKE_COMMAND} -S ${CONSUMER_SOURCE_DIR} -B ${WORK_DIR}/build
    -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release)
run("build" ${CMAKE_COMMAND} --build ${WORK_DIR}/build)
# The presets come from the installed config folder (README: $PRENAV_CONFIG_DIR).
set(env ${CMAKE_COMMAND} -E env PRENAV_CONFIG_DIR=${prefix}/share/prenav/config)
run("consumer_c" ${env} ${WORK_DIR}/build/consumer_c ${WORK_DIR}/dataset
    ${CONSUMER_SOURCE_DIR}/navigator.yaml ${WORK_DIR}/c.txt)
run("consumer_cpp" ${env} ${WORK_DIR}/build/consumer_cpp ${WORK_DIR}/dataset
    ${CONSUMER_SOURCE_DIR}/navigator.yaml ${WORK_DIR}/cpp.txt)
file(READ ${WORK_DIR}/c.txt c_text)
file(READ ${WORK_DIR}/cpp.txt cpp_text)
string(LENGTH "${c_text}" n)
if(n EQUAL 0)
  message(FATAL_ERROR "the C consumer wrote no solution")
endif()
if(NOT c_text STREQUAL cpp_text)
  message(FATAL_ERROR "the C and C++ consumers disagree:\nC:\n${c_text}\nC++:\n${cpp_text}")
endif()
message(STATUS "C and C++ solutions agree:\n${c_text}")
