cmake_minimum_required(VERSION 3.25)
project(prenav_consumer LANGUAGES C CXX)
find_package(prenav CONFIG REQUIRED)
# The same loop twice: against the C API and against the C++ one.
add_executable(consumer_c consumer.c)
target_link_libraries(consumer_c PRIVATE prenav::prenav)
add_executable(consumer_cpp consumer.cpp)
target_link_libraries(consumer_cpp PRIVATE prenav::prenav)
target_compile_features(consumer_cpp PRIVATE cxx_std_17)
