# The `vkslam` command-line tool (subcommands: devices, normals, planes, eval, odometry, register).
find_package(CLI11 CONFIG QUIET)
if(NOT CLI11_FOUND)
  message(FATAL_ERROR
    "The vkslam tool needs CLI11 2.x (Debian: apt install libcli11-dev); "
    "or set CLI11_DIR to a CLI11 install containing CLI11Config.cmake.")
endif()

find_package(nlohmann_json 3 QUIET)
if(NOT nlohmann_json_FOUND)
  message(FATAL_ERROR "The vkslam tool needs nlohmann_json >= 3 for `vkslam planes --json` "
                      "(Debian: apt install nlohmann-json3-dev)")
endif()

# Every .cpp under cli/.
file(GLOB_RECURSE cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(vkslam_cli ${cli_sources})
set_target_properties(vkslam_cli PROPERTIES OUTPUT_NAME vkslam)
target_compile_features(vkslam_cli PRIVATE cxx_std_17)
target_link_libraries(vkslam_cli PRIVATE vkslam::vkslam CLI11::CLI11 nlohmann_json::nlohmann_json)
# nlohmann-json and Eigen are header-only and slow to parse: once, as a precompiled header.
# (CLI11 is included by vkslam_main.cpp alone.)
target_precompile_headers(vkslam_cli PRIVATE <nlohmann/json.hpp> <Eigen/Core> <Eigen/Geometry>)

install(TARGETS vkslam_cli RUNTIME DESTINATION bin)
