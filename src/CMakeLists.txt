# One library; each stage is a folder (geo ins dynamics filter render vision update sim io).
# Sources are collected per folder so a new file in a stage needs no edit here.
set(PRENAV_STAGES geo io ins dynamics filter render vision update nav eval sim replay viz capi)
set(PRENAV_SOURCES "")
foreach(stage IN LISTS PRENAV_STAGES)
  file(GLOB stage_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${stage}/*.cpp)
  list(APPEND PRENAV_SOURCES ${stage_sources})
endforeach()

add_library(prenav ${PRENAV_SOURCES})
add_library(prenav::prenav ALIAS prenav)
target_include_directories(prenav PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(prenav
  PUBLIC Eigen3::Eigen yaml-cpp ${OpenCV_LIBS} Threads::Threads
  PRIVATE $<BUILD_INTERFACE:prenav_warnings> fmt::fmt assimp::assimp
          nlohmann_json::nlohmann_json PkgConfig::EPOXY PkgConfig::EGL)
target_compile_definitions(prenav PRIVATE
  PRENAV_SHADER_BUILD_DIR="${PRENAV_SHADER_BUILD_DIR}"
  PRENAV_SHADER_INSTALL_DIR="${PRENAV_SHADER_INSTALL_DIR}"
  PRENAV_CONFIG_INSTALL_DIR="${CMAKE_INSTALL_FULL_DATADIR}/prenav/config"
  PRENAV_CONFIG_SOURCE_DIR="${PRENAV_CONFIG_SOURCE_DIR}")
# dladdr (io/data_paths.cpp): in libc since glibc 2.34, in libdl before.
target_link_libraries(prenav PRIVATE ${CMAKE_DL_LIBS})
# A C program linking the static library links the C++ runtime too (the shared one names it).
get_target_property(prenav_type prenav TYPE)
if(prenav_type STREQUAL "STATIC_LIBRARY")
  target_link_libraries(prenav INTERFACE $<$<LINK_LANGUAGE:C>:stdc++> $<$<LINK_LANGUAGE:C>:m>)
endif()
set_target_properties(prenav PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})

# Build-tree copy of the shaders, refreshed whenever one changes.
file(GLOB PRENAV_SHADERS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/shaders/*)
set(shader_copies "")
foreach(shader IN LISTS PRENAV_SHADERS)
  get_filename_component(name ${shader} NAME)
  add_custom_command(OUTPUT ${PRENAV_SHADER_BUILD_DIR}/${name}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${shader} ${PRENAV_SHADER_BUILD_DIR}/${name}
    DEPENDS ${shader})
  list(APPEND shader_copies ${PRENAV_SHADER_BUILD_DIR}/${name})
endforeach()
add_custom_target(prenav_shaders ALL DEPENDS ${shader_copies})
add_dependencies(prenav prenav_shaders)
