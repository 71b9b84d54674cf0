# vkslam-bench: machine limits, engine overhead, vkslam kernels per backend, and optionally the
# PCL / Open3D peers, in one run. See bench/README.md.
include(GNUInstallDirs)

option(VKSLAM_BENCH_PEERS
       "Build PCL and Open3D normal-estimation, plane-segmentation and registration baselines into vkslam-bench (Debian: libpcl-dev, libopen3d-dev)"
       OFF)

find_package(nlohmann_json 3 QUIET)
if(NOT nlohmann_json_FOUND)
  message(FATAL_ERROR "vkslam-bench needs nlohmann_json >= 3: install the Debian package "
                      "nlohmann-json3-dev")
endif()
find_package(OpenMP QUIET COMPONENTS CXX)
if(NOT OpenMP_CXX_FOUND)
  message(FATAL_ERROR "vkslam-bench needs OpenMP for C++: with GCC it ships with g++ "
                      "(Debian: libgomp1); with Clang install libomp-dev")
endif()

find_package(CLI11 CONFIG QUIET)
if(NOT CLI11_FOUND)
  message(FATAL_ERROR "vkslam-bench needs CLI11 2.x: install the Debian package libcli11-dev")
endif()

# One file per section (bench.h); the peers (peers/) are added below behind VKSLAM_BENCH_PEERS.
file(GLOB VKSLAM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(vkslam_bench ${VKSLAM_BENCH_SOURCES})
set_target_properties(vkslam_bench PROPERTIES OUTPUT_NAME vkslam-bench)
target_compile_features(vkslam_bench PRIVATE cxx_std_17)
target_compile_definitions(vkslam_bench PRIVATE
  VKSLAM_BENCH_DEFAULT_DEPTH="${CMAKE_CURRENT_SOURCE_DIR}/../tests/data/tum_fr1_xyz/depth/1305031102.262886.png"
  VKSLAM_BENCH_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/../tests/data"
  # Outside the repository: the shared data next to it (../shared/data).
  VKSLAM_BENCH_ODOMETRY_FOLDER="${CMAKE_CURRENT_SOURCE_DIR}/../../shared/data/tum_fr1_rpy_seg_a"
  # The default JSON results folder (--json overrides): in the source tree, to be committed.
  VKSLAM_BENCH_RESULTS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/results")
target_link_libraries(vkslam_bench PRIVATE
  vkslam::vkslam
  CLI11::CLI11
  nlohmann_json::nlohmann_json
  OpenMP::OpenMP_CXX
)

if(VKSLAM_BENCH_PEERS)
  # Debian's PCL crashes at once when code including its headers is built with -march=native
  # (Eigen alignment differs from the library's). The peer libraries below never link vkslam, so
  # no flag of the library's reaches them; a global flag would.
  if(CMAKE_CXX_FLAGS MATCHES "-march=native" OR CMAKE_CXX_FLAGS_RELEASE MATCHES "-march=native")
    message(FATAL_ERROR "VKSLAM_BENCH_PEERS=ON: CMAKE_CXX_FLAGS contains -march=native, which "
                        "makes Debian's PCL crash in the peer benchmarks; set the flag per "
                        "target instead, or set VKSLAM_BENCH_PEERS=OFF")
  endif()

  # PCL's config looks for VTK as an optional dependency of its header-only 2d module, and
  # VTK's config then fails at generate time without MPI for C. None of libpcl_common,
  # libpcl_features and libpcl_segmentation links VTK, so the search is switched off while PCL
  # is found. kdtree, filters and registration: the registration peers (peers_registration.h).
  set(CMAKE_DISABLE_FIND_PACKAGE_VTK TRUE)
  find_package(PCL 1.10 QUIET COMPONENTS common features segmentation kdtree filters registration)
  unset(CMAKE_DISABLE_FIND_PACKAGE_VTK)
  if(NOT PCL_FOUND)
    message(FATAL_ERROR "VKSLAM_BENCH_PEERS=ON needs PCL (components common, features, segmentation, "
                        "kdtree, filters, registration): install "
                        "the Debian package libpcl-dev, or configure with -DVKSLAM_BENCH_PEERS=OFF")
  endif()
  find_package(Open3D QUIET)
  if(NOT Open3D_FOUND)
    message(FATAL_ERROR "VKSLAM_BENCH_PEERS=ON needs Open3D: install the Debian package "
                        "libopen3d-dev, or configure with -DVKSLAM_BENCH_PEERS=OFF")
  endif()
  message(STATUS "vkslam-bench peers: PCL ${PCL_VERSION}, Open3D ${Open3D_VERSION}")

  # One library per peer so neither sees the other's headers; neither sees vkslam's.
  add_library(vkslam_bench_pcl STATIC peers/peers_pcl.cpp peers/peers_pcl_registration.cpp)
  target_compile_features(vkslam_bench_pcl PRIVATE cxx_std_17)
  target_include_directories(vkslam_bench_pcl SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_compile_definitions(vkslam_bench_pcl PRIVATE ${PCL_DEFINITIONS})
  # PCL_LIBRARIES: the found components and what they need (the estimator instantiates
  # pcl::search / kdtree code); VTK is not among them (see above).
  # OpenMP: the parallel-query variant of the 1-NN peer (peers_registration.h).
  target_link_libraries(vkslam_bench_pcl PRIVATE ${PCL_LIBRARIES} OpenMP::OpenMP_CXX)

  add_library(vkslam_bench_open3d STATIC peers/peers_open3d.cpp peers/peers_open3d_odometry.cpp
              peers/peers_open3d_registration.cpp peers/peers_open3d_pose_graph.cpp
              peers/peers_open3d_tsdf.cpp)
  target_compile_features(vkslam_bench_open3d PRIVATE cxx_std_17)
  target_link_libraries(vkslam_bench_open3d PRIVATE Open3D::Open3D OpenMP::OpenMP_CXX)

  # Open3D RGB-D odometry on TUM folders against ground truth (peers_odometry.h). Not a peer
  # library: it uses vkslam's readers and evaluation, and sees Open3D only through that header.
  add_executable(vkslam_peer_odometry_check peers/peer_odometry_check.cpp)
  target_compile_features(vkslam_peer_odometry_check PRIVATE cxx_std_17)
  target_link_libraries(vkslam_peer_odometry_check PRIVATE vkslam::vkslam vkslam_bench_open3d)

  # PCL and Open3D ICP / GICP and 1-NN queries on the Stanford bunny and Velodyne pairs against
  # their references (peers_registration.h): the accuracy bar for vkslam's ICP. It reads the
  # clouds through the Open3D peer, so it needs only Eigen of vkslam's dependencies.
  add_executable(vkslam_peer_registration_check peers/peer_registration_check.cpp)
  target_compile_features(vkslam_peer_registration_check PRIVATE cxx_std_17)
  target_compile_definitions(vkslam_peer_registration_check PRIVATE
    VKSLAM_BENCH_SHARED_DATA="${CMAKE_CURRENT_SOURCE_DIR}/../../shared/data")
  target_link_libraries(vkslam_peer_registration_check PRIVATE Eigen3::Eigen vkslam_bench_pcl
                        vkslam_bench_open3d)

  target_link_libraries(vkslam_bench PRIVATE vkslam_bench_pcl vkslam_bench_open3d)
  target_compile_definitions(vkslam_bench PRIVATE VKSLAM_BENCH_HAVE_PEERS=1)
endif()

# Not installed: the bench reads its default data (tests/data, ../shared/data) from the source
# tree it was built in, so it runs from the build tree (build/bench/vkslam-bench).
