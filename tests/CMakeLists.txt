vkslam_require(GTest libgtest-dev)
include(GoogleTest)
vkslam_require(nlohmann_json nlohmann-json3-dev 3)  # reads the PCL fixtures in data/pcl_omps

# Every .cpp of the folders that mirror the sources (support/, engine/, kernels/, host/); the
# fuzz targets and the install test are projects of their own.
file(GLOB_RECURSE test_sources CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/engine/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/kernels/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/host/*.cpp)
add_executable(vkslam_tests ${test_sources})
# The test code itself is light at run time and heavy to compile (GoogleTest, Eigen): -O1 (it
# comes after the build type's flags, so it wins) roughly halves its compile time; the library
# under test keeps the build type's optimisation.
target_compile_options(vkslam_tests PRIVATE -O1)
if(VKSLAM_SANITIZE)
  # The sanitizer build checks the library in full. In the test code, whose templates
  # (GoogleTest matchers, Eigen, Ceres' test utilities) are most of that build's compile time,
  # UBSan's pointer checks (dynamic type, null, alignment, object size) are left out: they
  # doubled its compile time. ASan and UBSan's arithmetic checks stay on there too.
  target_compile_options(vkslam_tests PRIVATE -fno-sanitize=vptr,null,alignment,object-size)
  target_compile_definitions(vkslam_tests PRIVATE VKSLAM_SANITIZER_BUILD)
endif()
# Every test file parses GoogleTest and Eigen: parsed once into a precompiled header instead.
target_precompile_headers(vkslam_tests PRIVATE <gtest/gtest.h> <gmock/gmock.h> <Eigen/Core>
                          <Eigen/Geometry> <string> <vector>)
target_include_directories(vkslam_tests PRIVATE ${VKSLAM_INCLUDE_ROOT}/tests ${VKSLAM_INCLUDE_ROOT}/shaders)
target_link_libraries(vkslam_tests PRIVATE vkslam::vkslam Vulkan::Headers glm::glm nlohmann_json::nlohmann_json
                      GTest::gmock GTest::gtest_main)
# Real data beyond the bundled fixtures (accuracy tests skip without it; VKSLAM_SHARED_DATA
# overrides the path at run time).
target_compile_definitions(vkslam_tests PRIVATE VKSLAM_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
                           VKSLAM_SHARED_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data")
gtest_discover_tests(vkslam_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

# Every embedded shader passes spirv-val.
find_program(SPIRV_VAL spirv-val)
if(NOT SPIRV_VAL)
  message(FATAL_ERROR "vkslam tests need spirv-val: apt-get install spirv-tools")
endif()
foreach(spv ${VKSLAM_SHADER_SPV})
  get_filename_component(name ${spv} NAME_WE)
  add_test(NAME spirv_val.${name} COMMAND ${SPIRV_VAL} --target-env vulkan1.1 ${spv})
endforeach()

# The layering holds: a kernels file cannot include a host header (tests/layering/).
add_test(NAME layering.kernels_cannot_include_host
  COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER}
    "-DROOTS=$<JOIN:$<TARGET_PROPERTY:vkslam_kernels,INCLUDE_DIRECTORIES>, >"
    -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/layering/kernels_include_host.cpp
    -P ${CMAKE_CURRENT_SOURCE_DIR}/layering/check_layering.cmake)

# Install the package into a scratch prefix, build tests/install_app against it with
# find_package(vkslam), run it on a bundled frame.
add_test(NAME install.find_package_app
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${CMAKE_BINARY_DIR}
    -DAPP_DIR=${CMAKE_CURRENT_SOURCE_DIR}/install_app
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_app_work
    -DFRAME=${CMAKE_CURRENT_SOURCE_DIR}/data/tum_fr1_xyz/depth/1305031102.262886.png
    -DCONFIG=$<CONFIG>
    -P ${CMAKE_CURRENT_SOURCE_DIR}/install_app/run.cmake)
set_tests_properties(install.find_package_app PROPERTIES TIMEOUT 600)

# The command-line tool on bundled data (when it is built): `vkslam eval` of the fr1/rpy ground
# truth against itself gives zero error and writes its JSON and plot; a missing file is named.
if(TARGET vkslam_cli)
  set(gt ${CMAKE_CURRENT_SOURCE_DIR}/data/tum_fr1_rpy/groundtruth.txt)
  add_test(NAME cli.eval_ate_of_ground_truth
    COMMAND vkslam_cli eval ate --gt ${gt} --est ${gt} --json ${CMAKE_CURRENT_BINARY_DIR}/eval_ate.json
            --plot ${CMAKE_CURRENT_BINARY_DIR}/eval_ate.png)
  set_tests_properties(cli.eval_ate_of_ground_truth PROPERTIES
    PASS_REGULAR_EXPRESSION "ATE translation +rmse +0\\.000000 +mean")
  add_test(NAME cli.eval_rpe_per_frame COMMAND vkslam_cli eval rpe --gt ${gt} --est ${gt} --delta-unit f)
  set_tests_properties(cli.eval_rpe_per_frame PROPERTIES
    PASS_REGULAR_EXPRESSION "RPE rotation +rmse +0\\.000000 .*deg per frame")
  set(pair ${CMAKE_CURRENT_SOURCE_DIR}/data/tum_fr1_xyz)
  add_test(NAME cli.odometry_on_the_bundled_pair
    COMMAND vkslam_cli odometry ${pair} --out ${CMAKE_CURRENT_BINARY_DIR}/odometry_pair.txt --mode hybrid
            --json ${CMAKE_CURRENT_BINARY_DIR}/odometry_pair.json)
  set_tests_properties(cli.odometry_on_the_bundled_pair PROPERTIES
    PASS_REGULAR_EXPRESSION "frames 2  tracked 2  refused 0.*relative motion error 0\\.00[0-2][0-9] m  0\\.[0-4]")
  add_test(NAME cli.odometry_missing_folder COMMAND vkslam_cli odometry /nonexistent/tum --out x.txt)
  set_tests_properties(cli.odometry_missing_folder PROPERTIES
    PASS_REGULAR_EXPRESSION "/nonexistent/tum/rgb.txt")
  # `vkslam register` on the bundled bunny scans, started 5 deg / 1 cm from the truth: within
  # 1 deg and 2 mm of it.
  set(bunny ${CMAKE_CURRENT_SOURCE_DIR}/data/stanford_bunny)
  add_test(NAME cli.register_bunny
    COMMAND vkslam_cli register ${bunny}/bun045.ply ${bunny}/bun000.ply --method p2l
            --init ${bunny}/bun045_to_bun000_init.txt --reference ${bunny}/bun045_to_bun000_truth.txt
            --voxel 0.005 0.002 0 --max-distance 0.03 0.008 0.003
            --out ${CMAKE_CURRENT_BINARY_DIR}/register_bunny.txt
            --aligned ${CMAKE_CURRENT_BINARY_DIR}/register_bunny.ply
            --json ${CMAKE_CURRENT_BINARY_DIR}/register_bunny.json)
  set_tests_properties(cli.register_bunny PROPERTIES
    PASS_REGULAR_EXPRESSION "error vs reference: rotation 0\\.[0-9]+ deg  translation 0\\.00[01][0-9]+ m")
  # `vkslam register --mesh`: a scan onto its mesh (tests/data/meshes, generated by
  # make_room_corner.py), started 5 deg / 4 cm from the truth: within 0.1 deg and 1 mm of it.
  set(meshes ${CMAKE_CURRENT_SOURCE_DIR}/data/meshes)
  add_test(NAME cli.register_onto_mesh
    COMMAND vkslam_cli register ${meshes}/room_corner_scan.xyz ${meshes}/room_corner.ply --mesh
            --method p2l --init ${meshes}/room_corner_init.txt
            --reference ${meshes}/room_corner_truth.txt --voxel 0.05 0 --max-distance 0.2 0.05
            --out ${CMAKE_CURRENT_BINARY_DIR}/register_mesh.txt)
  set_tests_properties(cli.register_onto_mesh PROPERTIES
    PASS_REGULAR_EXPRESSION "error vs reference: rotation 0\\.0[0-9]+ deg  translation 0\\.000[0-9]+ m")
  add_test(NAME cli.register_mesh_without_faces
    COMMAND vkslam_cli register ${meshes}/room_corner_scan.xyz ${bunny}/bun000.ply --mesh --out x.txt)
  set_tests_properties(cli.register_mesh_without_faces PROPERTIES
    PASS_REGULAR_EXPRESSION "no 'element face' in the header")
  add_test(NAME cli.register_missing_file
    COMMAND vkslam_cli register /nonexistent/a.ply ${bunny}/bun000.ply --out x.txt)
  set_tests_properties(cli.register_missing_file PROPERTIES PASS_REGULAR_EXPRESSION "/nonexistent/a.ply")
  add_test(NAME cli.eval_missing_file COMMAND vkslam_cli eval rpe --gt /nonexistent/gt.txt --est ${gt})
  set_tests_properties(cli.eval_missing_file PROPERTIES
    PASS_REGULAR_EXPRESSION "cannot open TUM trajectory '/nonexistent/gt.txt'")
endif()
