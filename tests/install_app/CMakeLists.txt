# A user's application: finds the installed vkslam package and links vkslam::vkslam.
cmake_minimum_required(VERSION 3.20)
project(vkslam_install_app LANGUAGES CXX)
# An application on an older standard: vkslam's exported target raises it to the C++17 its
# public headers need.
set(CMAKE_CXX_STANDARD 14)
find_package(vkslam 0.1 REQUIRED)
add_executable(normals_app main.cpp)
target_link_libraries(normals_app PRIVATE vkslam::vkslam)
