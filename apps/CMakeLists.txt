# Thin applications: each apps/<name>.cpp is the executable <name>.
find_package(CLI11 CONFIG REQUIRED)
file(GLOB apps CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(app_source IN LISTS apps)
  get_filename_component(name ${app_source} NAME_WE)
  add_executable(${name} ${app_source})
  target_link_libraries(${name} PRIVATE prenav::prenav prenav_warnings fmt::fmt
                        CLI11::CLI11 nlohmann_json::nlohmann_json)
  target_compile_definitions(${name} PRIVATE PRENAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             PRENAV_CONFIG_INSTALL_DIR="${CMAKE_INSTALL_FULL_DATADIR}/prenav/config")
  install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endforeach()
