# Install the build tree into a scratch prefix and MOVE it (the package must be relocatable);
# record a short simulated run as a dataset; configure and build three consumer projects that
# find the moved package with find_package(prenav CONFIG REQUIRED) - a C program and a C++ one
# (test/consumer), and the same C program in a C-only project beside README's C snippet
# (test/consumer/c_only) -, replay the dataset with each with PRENAV_CONFIG_DIR unset, and
# require their solutions to agree number for number. The navigator names an IMU preset that
# only the moved prefix holds, so it is found beside the installed library or not at all.
set(built ${WORK_DIR}/prefix_at_install)
set(prefix ${WORK_DIR}/prefix)
file(REMOVE_RECURSE ${WORK_DIR})
function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
  endif()
  message(STATUS "${what}: ${out}")
endfunction()
run("install" ${CMAKE_COMMAND} --install ${PRENAV_BINARY_DIR} --prefix ${built})
file(RENAME ${built} ${prefix})
file(COPY_FILE ${prefix}/share/prenav/config/imu/h764g.yaml
     ${prefix}/share/prenav/config/imu/consumer_moved.yaml)
file(READ ${CONSUMER_SOURCE_DIR}/navigator.yaml nav_text)
string(REPLACE "imu_preset: h764g" "imu_preset: consumer_moved" nav_text "${nav_text}")
string(REPLACE "../../assets/kc135r.yaml" "${prefix}/share/prenav/assets/kc135r.yaml" nav_text
       "${nav_text}")
file(WRITE ${WORK_DIR}/navigator.yaml "${nav_text}")

# README's C snippet: the ```c block after the marker line.
file(READ ${PRENAV_SOURCE_DIR}/README.md readme)
string(FIND "${readme}" "<!-- the C loop: test/consumer compiles it -->" at)
if(at EQUAL -1)
  message(FATAL_ERROR "README.md has no C snippet marker")
endif()
string(SUBSTRING "${readme}" ${at} -1 readme)
string(FIND "${readme}" "```c\n" begin)
string(FIND "${readme}" "\n```\n" end)
math(EXPR begin "${begin} + 5")
math(EXPR length "${end} - ${begin} + 1")
string(SUBSTRING "${readme}" ${begin} ${length} snippet)
file(WRITE ${WORK_DIR}/readme_snippet.c "${snippet}")

run("dataset" ${PRENAV_SIM} ${CONSUMER_SOURCE_DIR}/short_scenario.yaml --no-plots
    --out ${WORK_DIR}/sim --write-dataset ${WORK_DIR}/dataset)
run("configure" ${CMAKE_COMMAND} -S ${CONSUMER_SOURCE_DIR} -B ${WORK_DIR}/build
    -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release)
run("build" ${CMAKE_COMMAND} --build ${WORK_DIR}/build)
run("configure C-only" ${CMAKE_COMMAND} -S ${CONSUMER_SOURCE_DIR}/c_only -B ${WORK_DIR}/build_c
    -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release
    -DREADME_SNIPPET=${WORK_DIR}/readme_snippet.c)
run("build C-only" ${CMAKE_COMMAND} --build ${WORK_DIR}/build_c)
set(env ${CMAKE_COMMAND} -E env --unset=PRENAV_CONFIG_DIR --unset=PRENAV_SHADER_DIR)
foreach(consumer consumer_c consumer_cpp c_only)
  if(consumer STREQUAL "c_only")
    set(exe ${WORK_DIR}/build_c/consumer_c_only)
  else()
    set(exe ${WORK_DIR}/build/${consumer})
  endif()
  run(${consumer} ${env} ${exe} ${WORK_DIR}/dataset ${WORK_DIR}/navigator.yaml
      ${WORK_DIR}/${consumer}.txt)
endforeach()
file(READ ${WORK_DIR}/consumer_c.txt c_text)
file(READ ${WORK_DIR}/consumer_cpp.txt cpp_text)
file(READ ${WORK_DIR}/c_only.txt c_only_text)
string(LENGTH "${c_text}" n)
if(n EQUAL 0)
  message(FATAL_ERROR "the C consumer wrote no solution")
endif()
if(NOT c_text STREQUAL cpp_text)
  message(FATAL_ERROR "the C and C++ consumers disagree:\nC:\n${c_text}\nC++:\n${cpp_text}")
endif()
if(NOT c_text STREQUAL c_only_text)
  message(FATAL_ERROR "the C-only project's consumer disagrees:\n${c_only_text}")
endif()
message(STATUS "C, C++ and C-only solutions agree:\n${c_text}")
