# A C-only project (no C++ enabled) against the installed package: the C consumer links with
# the C linker, and README's C snippet (extracted by run_consumer.cmake) compiles as written.
cmake_minimum_required(VERSION 3.25)
project(prenav_c_only LANGUAGES C)
find_package(prenav CONFIG REQUIRED)
add_executable(consumer_c_only ${CMAKE_CURRENT_SOURCE_DIR}/../consumer.c)
target_link_libraries(consumer_c_only PRIVATE prenav::prenav)
add_library(readme_snippet OBJECT ${README_SNIPPET})
target_link_libraries(readme_snippet PRIVATE prenav::prenav)
target_compile_options(readme_snippet PRIVATE -Wall -Wextra -Wpedantic -Werror)
