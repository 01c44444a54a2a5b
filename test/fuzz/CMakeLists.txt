# libFuzzer targets (clang only; configured when PRENAV_FUZZ=ON, which also instruments the
# library with -fsanitize=fuzzer-no-link,address,undefined - see the top-level CMakeLists.txt).
#   fuzz_config   io::ConfigNode::load_string and every YAML reader of the project
#   fuzz_dataset  io::load_dataset: the ASL/EuRoC CSV readers (IMU, camera, ground truth)
# Seed corpora: test/fuzz/corpus/<name>/. Run them with scripts/run-fuzzers.sh.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "PRENAV_FUZZ needs clang (libFuzzer): configure with CMAKE_CXX_COMPILER=clang++")
endif()

file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_fuzz.cpp)
foreach(fuzz_source IN LISTS fuzz_sources)
  get_filename_component(name ${fuzz_source} NAME_WE)
  string(REGEX REPLACE "_fuzz$" "" stem ${name})
  set(target fuzz_${stem})
  add_executable(${target} ${fuzz_source})
  target_link_libraries(${target} PRIVATE prenav::prenav prenav_warnings fmt::fmt)
  target_compile_definitions(${target} PRIVATE PRENAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
