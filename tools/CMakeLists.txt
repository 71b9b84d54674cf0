# The `vkslam` command-line tool (subcommands: devices, normals).
find_package(CLI11 CONFIG QUIET)
if(NOT CLI11_FOUND)
  message(FATAL_ERROR
    "The vkslam tool needs CLI11 2.x (Debian: apt install libcli11-dev); "
    "or set CLI11_DIR to a CLI11 install containing CLI11Config.cmake.")
endif()

add_executable(vkslam_cli
  vkslam_main.cpp
  cmd_devices.cpp
  cmd_normals.cpp
)
set_target_properties(vkslam_cli PROPERTIES OUTPUT_NAME vkslam)
target_compile_features(vkslam_cli PRIVATE cxx_std_17)
target_link_libraries(vkslam_cli PRIVATE vkslam::vkslam CLI11::CLI11)

install(TARGETS vkslam_cli RUNTIME DESTINATION bin)
