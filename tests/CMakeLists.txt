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
                      liblzf::liblzf GTest::gmock GTest::gtest_main)  # liblzf: PCD test bodies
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
  # vkslam_cli_test(NAME cli.x EXIT <status> [OUTPUT <regex>] [NOT_OUTPUT <regex>]
  #                 [EXISTS <files>...] [ABSENT <files>...] [KEEP <files>...] COMMAND <args>...)
  # Runs `vkslam <args>` through tests/cli/run_cli.cmake, which checks the exit status, the
  # combined stdout + stderr against the regexes (no ';' in them), and the files (see there).
  set(cli_out ${CMAKE_CURRENT_BINARY_DIR}/cli)
  file(MAKE_DIRECTORY ${cli_out})
  function(vkslam_cli_test)
    cmake_parse_arguments(PARSE_ARGV 0 T "" "NAME;EXIT;OUTPUT;NOT_OUTPUT"
                          "EXISTS;ABSENT;KEEP;COMMAND")
    if(NOT T_NAME MATCHES "^cli\\." OR NOT DEFINED T_EXIT OR NOT T_COMMAND)
      message(FATAL_ERROR "vkslam_cli_test: NAME cli.*, EXIT and COMMAND are required")
    endif()
    set(checks -DEXIT=${T_EXIT})
    foreach(key OUTPUT NOT_OUTPUT)
      if(DEFINED T_${key})
        list(APPEND checks "-D${key}=${T_${key}}")
      endif()
    endforeach()
    foreach(key EXISTS ABSENT KEEP)
      if(T_${key})
        string(REPLACE ";" "|" files "${T_${key}}")
        list(APPEND checks "-D${key}=${files}")
      endif()
    endforeach()
    add_test(NAME ${T_NAME}
             COMMAND ${CMAKE_COMMAND} ${checks} -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/run_cli.cmake
                     -- $<TARGET_FILE:vkslam_cli> ${T_COMMAND}
             WORKING_DIRECTORY ${cli_out})
  endfunction()

  set(gt ${CMAKE_CURRENT_SOURCE_DIR}/data/tum_fr1_rpy/groundtruth.txt)
  set(pair ${CMAKE_CURRENT_SOURCE_DIR}/data/tum_fr1_xyz)
  set(bunny ${CMAKE_CURRENT_SOURCE_DIR}/data/stanford_bunny)
  set(meshes ${CMAKE_CURRENT_SOURCE_DIR}/data/meshes)
  set(clouds ${CMAKE_CURRENT_SOURCE_DIR}/data/point_clouds)
  set(fixtures ${CMAKE_CURRENT_SOURCE_DIR}/cli/data)
  set(depth ${pair}/depth/1305031102.160407.png)

  # --- successful runs -------------------------------------------------------------------------
  vkslam_cli_test(NAME cli.eval_ate_of_ground_truth EXIT 0
    OUTPUT "pairs [0-9]+  distinct ground-truth poses [0-9]+.*ATE translation +rmse +0\\.000000 +mean"
    EXISTS ${cli_out}/eval_ate.json ${cli_out}/eval_ate.png
    COMMAND eval ate --gt ${gt} --est ${gt} --json ${cli_out}/eval_ate.json
            --plot ${cli_out}/eval_ate.png)
  vkslam_cli_test(NAME cli.eval_rpe_per_frame EXIT 0
    OUTPUT "RPE rotation +rmse +0\\.000000 .*deg per frame"
    COMMAND eval rpe --gt ${gt} --est ${gt} --delta-unit f)
  vkslam_cli_test(NAME cli.odometry_on_the_bundled_pair EXIT 0
    OUTPUT "frames 2  tracked 2  refused 0.*relative motion error 0\\.00[0-2][0-9] m  0\\.[0-4]"
    EXISTS ${cli_out}/odometry_pair.txt ${cli_out}/odometry_pair.json
    COMMAND odometry ${pair} --out ${cli_out}/odometry_pair.txt --mode hybrid
            --json ${cli_out}/odometry_pair.json)
  # `vkslam register` on the bundled bunny scans, started 5 deg / 1 cm from the truth: within
  # 1 deg and 2 mm of it.
  vkslam_cli_test(NAME cli.register_bunny EXIT 0
    OUTPUT "error vs reference: rotation 0\\.[0-9]+ deg  translation 0\\.00[01][0-9]+ m"
    EXISTS ${cli_out}/register_bunny.txt ${cli_out}/register_bunny.ply ${cli_out}/register_bunny.json
    COMMAND register ${bunny}/bun045.ply ${bunny}/bun000.ply --method p2l
            --init ${bunny}/bun045_to_bun000_init.txt --reference ${bunny}/bun045_to_bun000_truth.txt
            --voxel 0.005 0.002 0 --max-distance 0.03 0.008 0.003
            --out ${cli_out}/register_bunny.txt --aligned ${cli_out}/register_bunny.ply
            --json ${cli_out}/register_bunny.json)
  # `vkslam register --mesh`: a scan onto its mesh (tests/data/meshes, generated by
  # make_room_corner.py), started 5 deg / 4 cm from the truth: within 0.1 deg and 1 mm of it.
  vkslam_cli_test(NAME cli.register_onto_mesh EXIT 0
    OUTPUT "error vs reference: rotation 0\\.0[0-9]+ deg  translation 0\\.000[0-9]+ m"
    EXISTS ${cli_out}/register_mesh.txt
    COMMAND register ${meshes}/room_corner_scan.xyz ${meshes}/room_corner.ply --mesh
            --method p2l --init ${meshes}/room_corner_init.txt
            --reference ${meshes}/room_corner_truth.txt --voxel 0.05 0 --max-distance 0.2 0.05
            --out ${cli_out}/register_mesh.txt)

  # `vkslam graph optimize` on the bundled tiny grid (9 poses, 11 edges): the SE-Sync objective
  # falls from the file's poses (256.3) to a minimum below the chordal start (28.7).
  set(graphs ${CMAKE_CURRENT_SOURCE_DIR}/data/pose_graphs)
  vkslam_cli_test(NAME cli.graph_optimize_tiny_grid EXIT 0
    OUTPUT "nodes 9  edges 11  \\(odometry 8, loop 3\\).*SE-Sync objective +input 2\\.56[0-9]+e\\+02  initial 2\\.86[0-9]+e\\+01  final 1\\.8[0-9]+e\\+01.*termination converged"
    EXISTS ${cli_out}/graph_tiny.g2o ${cli_out}/graph_tiny.json
    COMMAND graph optimize ${graphs}/tinyGrid3D.g2o --weighting isotropic --init chordal
            --out ${cli_out}/graph_tiny.g2o --json ${cli_out}/graph_tiny.json)

  # `vkslam slam` on the bundled fr1/xyz pair (two frames: no loop, which needs frames 3 s apart):
  # the trajectory, the keyframe graph, the odometry alone and the summary before and after.
  vkslam_cli_test(NAME cli.slam_on_the_bundled_pair EXIT 0
    OUTPUT "frames 2  keyframes [12]  refused 0  loops tried 0  accepted 0.*odometry only .*relative motion error 0\\.00[0-2][0-9] m.*with loop closure .*relative motion error 0\\.00[0-2][0-9] m"
    EXISTS ${cli_out}/slam.txt ${cli_out}/slam.g2o ${cli_out}/slam_odometry.txt ${cli_out}/slam.json
    COMMAND slam ${pair}
            --out ${cli_out}/slam.txt --graph ${cli_out}/slam.g2o
            --odometry-out ${cli_out}/slam_odometry.txt --json ${cli_out}/slam.json)

  # `vkslam fuse` of the bundled pair at its ground-truth poses: a mesh and its picture.
  vkslam_cli_test(NAME cli.fuse_the_bundled_pair EXIT 0
    OUTPUT "frames fused 2  without a pose 0  blocks [0-9]+ .*vertices [0-9]+  triangles [0-9]+"
    EXISTS ${cli_out}/fuse_pair.ply ${cli_out}/fuse_pair.png
    COMMAND fuse ${pair} --trajectory ${pair}/groundtruth.txt --mesh ${cli_out}/fuse_pair.ply)

  # --- bad input: exit status 1, a message naming the input ----------------------------------
  vkslam_cli_test(NAME cli.graph_edge_to_missing_node EXIT 1
    OUTPUT "g2o file '[^']*edge_to_missing_node\\.g2o' line 4: edge 1 -> 2 names vertex 2"
    ABSENT ${cli_out}/graph_bad.g2o
    COMMAND graph optimize ${fixtures}/edge_to_missing_node.g2o --out ${cli_out}/graph_bad.g2o)
  vkslam_cli_test(NAME cli.graph_bad_init_word EXIT 105
    OUTPUT "--init: gauss not in .odometry,chordal."
    COMMAND graph optimize ${graphs}/tinyGrid3D.g2o --init gauss)
  vkslam_cli_test(NAME cli.register_mesh_without_faces EXIT 1
    OUTPUT "no 'element face' in the header" ABSENT ${cli_out}/x.txt
    COMMAND register ${meshes}/room_corner_scan.xyz ${bunny}/bun000.ply --mesh --out x.txt)
  vkslam_cli_test(NAME cli.register_missing_file EXIT 1 OUTPUT "/nonexistent/a.ply"
    ABSENT ${cli_out}/x.txt
    COMMAND register /nonexistent/a.ply ${bunny}/bun000.ply --out x.txt)
  vkslam_cli_test(NAME cli.eval_missing_file EXIT 1
    OUTPUT "cannot open TUM trajectory '/nonexistent/gt.txt'"
    COMMAND eval rpe --gt /nonexistent/gt.txt --est ${gt})
  vkslam_cli_test(NAME cli.fuse_truncation_below_voxel EXIT 1
    OUTPUT "--trunc.*must be finite and at least --voxel" ABSENT ${cli_out}/x.ply
    COMMAND fuse ${pair} --trajectory ${pair}/groundtruth.txt --mesh x.ply --voxel 0.02
            --trunc 0.01)
  vkslam_cli_test(NAME cli.slam_missing_folder EXIT 1 OUTPUT "/nonexistent/tum/rgb.txt"
    ABSENT ${cli_out}/x.txt
    COMMAND slam /nonexistent/tum --out x.txt)
  vkslam_cli_test(NAME cli.slam_negative_max_frames EXIT 1 OUTPUT "--max-frames.*must be >= 0"
    ABSENT ${cli_out}/x.txt
    COMMAND slam ${pair} --max-frames -2 --out x.txt)
  vkslam_cli_test(NAME cli.odometry_missing_folder EXIT 1 OUTPUT "/nonexistent/tum/rgb.txt"
    ABSENT ${cli_out}/x.txt
    COMMAND odometry /nonexistent/tum --out x.txt)

  # Evaluation problems are not failures: a metric the frames cannot give is "unavailable
  # (reason)", a bad or empty groundtruth.txt a warning; exit 0, outputs written.
  vkslam_cli_test(NAME cli.odometry_metric_unavailable EXIT 0
    OUTPUT "ATE rmse [0-9.]+ m  RPE over 1 s unavailable \\(no pair .*RPE per frame"
    EXISTS ${cli_out}/three.txt ${cli_out}/three.json
    COMMAND odometry ${fixtures}/three_frames --backend cpu --out ${cli_out}/three.txt
            --json ${cli_out}/three.json)
  vkslam_cli_test(NAME cli.odometry_bad_groundtruth EXIT 0
    OUTPUT "warning: TUM trajectory '.*groundtruth.txt' line 29: .*no evaluation"
    NOT_OUTPUT "against .*groundtruth"
    EXISTS ${cli_out}/bad_gt.txt ${cli_out}/bad_gt.json
    COMMAND odometry ${fixtures}/bad_gt --backend cpu --out ${cli_out}/bad_gt.txt
            --json ${cli_out}/bad_gt.json)
  vkslam_cli_test(NAME cli.odometry_empty_groundtruth EXIT 0
    OUTPUT "warning: '.*groundtruth.txt' is empty \\(no poses\\). no evaluation"
    EXISTS ${cli_out}/empty_gt.txt
    COMMAND odometry ${fixtures}/empty_gt --backend cpu --out ${cli_out}/empty_gt.txt)

  # Write errors are errors, with the system's reason (D1).
  vkslam_cli_test(NAME cli.odometry_out_dev_full EXIT 1 OUTPUT "/dev/full.*No space left on device"
    COMMAND odometry ${pair} --backend cpu --out /dev/full)
  vkslam_cli_test(NAME cli.register_out_dev_full EXIT 1 OUTPUT "/dev/full.*No space left on device"
    COMMAND register ${bunny}/bun045.ply ${bunny}/bun000.ply --backend cpu --voxel 0.005
            --max-distance 0.03 --init ${bunny}/bun045_to_bun000_init.txt --out /dev/full)
  vkslam_cli_test(NAME cli.planes_json_dev_full EXIT 1 OUTPUT "/dev/full.*No space left on device"
    ABSENT ${cli_out}/planes_labels.png
    COMMAND planes --depth ${depth} --backend cpu --labels ${cli_out}/planes_labels.png
            --json /dev/full)

  # Outputs checked before any work: folder exists, not a directory, not an input (D2, D10, D14);
  # a command that fails leaves no new output behind.
  vkslam_cli_test(NAME cli.odometry_out_folder_missing EXIT 1
    OUTPUT "--out '.*nodir/t.txt': folder '.*nodir' does not exist" NOT_OUTPUT "\\[ *1/"
    COMMAND odometry ${pair} --backend cpu --out ${cli_out}/nodir/t.txt)
  vkslam_cli_test(NAME cli.normals_ply_folder_missing EXIT 1
    OUTPUT "--ply '.*nodir/x.ply': folder .* does not exist" ABSENT ${cli_out}/normals_new.png
    COMMAND normals --depth ${depth} --backend cpu --out ${cli_out}/normals_new.png
            --ply ${cli_out}/nodir/x.ply)
  vkslam_cli_test(NAME cli.register_json_folder_missing EXIT 1
    OUTPUT "--json '.*nodir/r.json': folder .* does not exist" NOT_OUTPUT "fitness"
    ABSENT ${cli_out}/register_new.txt
    COMMAND register ${bunny}/bun045.ply ${bunny}/bun000.ply --out ${cli_out}/register_new.txt
            --json ${cli_out}/nodir/r.json)
  vkslam_cli_test(NAME cli.register_out_is_a_directory EXIT 1 OUTPUT "--out '.*' is a directory"
    COMMAND register ${bunny}/bun045.ply ${bunny}/bun000.ply --out ${cli_out})
  vkslam_cli_test(NAME cli.register_out_is_the_source EXIT 1
    OUTPUT "--out '.*same.xyz' is an input of this command" KEEP ${cli_out}/same.xyz
    COMMAND register ${cli_out}/same.xyz ${bunny}/bun000.ply --out ${cli_out}/same.xyz)
  vkslam_cli_test(NAME cli.register_out_is_the_target_spelled_otherwise EXIT 1
    OUTPUT "is an input of this command" KEEP ${cli_out}/same2.xyz
    COMMAND register ${bunny}/bun000.ply ${cli_out}/same2.xyz --out ${cli_out}/./../cli/same2.xyz)
  vkslam_cli_test(NAME cli.register_reference_checked_first EXIT 1
    OUTPUT "matrix file '.*bun000.ply': number 1 'ply' is not a number" NOT_OUTPUT "fitness"
    ABSENT ${cli_out}/register_ref.txt
    COMMAND register ${bunny}/bun045.ply ${bunny}/bun000.ply --reference ${bunny}/bun000.ply
            --out ${cli_out}/register_ref.txt)

  # A failed registration writes nothing and keeps existing files (D7).
  vkslam_cli_test(NAME cli.register_failed_keeps_files EXIT 2 OUTPUT "FAILED.*no output written|no output written.*FAILED" NOT_OUTPUT "nan"
    KEEP ${cli_out}/failed.txt ${cli_out}/failed.json
    COMMAND register ${bunny}/bun000.ply ${CMAKE_CURRENT_SOURCE_DIR}/data/velodyne_pair/251370668.pcd
            --backend cpu --out ${cli_out}/failed.txt --json ${cli_out}/failed.json)

  # A converged result that is not credible is said so, with exit status 3 (D13): the bunny
  # scans overlap by half, and pairs within 4 mm cover a sixth of the source.
  vkslam_cli_test(NAME cli.register_not_credible EXIT 3
    OUTPUT "warning: converged, but fitness 0\\.[0-9]+ below --min-fitness 0\\.5"
    EXISTS ${cli_out}/not_credible.txt
    COMMAND register ${bunny}/bun045.ply ${bunny}/bun000.ply --backend cpu --voxel 0.005
            --max-distance 0.004 --out ${cli_out}/not_credible.txt)

  # Non-finite points are dropped with a note (D9).
  vkslam_cli_test(NAME cli.register_drops_non_finite_points EXIT 0
    OUTPUT "dropped [1-9][0-9]* non-finite points of .*organized_nan.pcd"
    EXISTS ${cli_out}/nan.txt
    COMMAND register ${clouds}/organized_nan.pcd ${clouds}/organized_nan.pcd --backend cpu
            --method p2p --voxel 0 --max-distance 1 --out ${cli_out}/nan.txt)

  # Flag values are checked with the flag's name (D8, D11).
  vkslam_cli_test(NAME cli.register_negative_loss_scale EXIT 1
    OUTPUT "--loss-scale = -1 must be finite and >= 0"
    COMMAND register ${bunny}/bun000.ply ${bunny}/bun000.ply --loss huber --loss-scale -1
            --out ${cli_out}/x.txt)
  vkslam_cli_test(NAME cli.register_nan_loss_scale EXIT 1 OUTPUT "--loss-scale = nan must be"
    COMMAND register ${bunny}/bun000.ply ${bunny}/bun000.ply --loss huber --loss-scale nan
            --out ${cli_out}/x.txt)
  vkslam_cli_test(NAME cli.register_negative_intensity_difference EXIT 1
    OUTPUT "--max-intensity-difference = -1 must be >= 0"
    COMMAND register ${bunny}/bun000.ply ${bunny}/bun000.ply --max-intensity-difference -1
            --out ${cli_out}/x.txt)
  vkslam_cli_test(NAME cli.register_infinite_max_distance EXIT 1
    OUTPUT "--max-distance = inf must be finite"
    COMMAND register ${bunny}/bun000.ply ${bunny}/bun000.ply --max-distance inf
            --out ${cli_out}/x.txt)
  vkslam_cli_test(NAME cli.normals_intrinsics_trailing_comma EXIT 1
    OUTPUT "--intrinsics '517.3,516.5,318.6,255.3,' must be four comma-separated numbers"
    COMMAND normals --depth ${depth} --intrinsics 517.3,516.5,318.6,255.3,
            --out ${cli_out}/x.png)
  vkslam_cli_test(NAME cli.odometry_negative_max_frames EXIT 1
    OUTPUT "--max-frames = -1 must be >= 0"
    COMMAND odometry ${pair} --max-frames -1 --out ${cli_out}/x.txt)
  vkslam_cli_test(NAME cli.planes_min_plane_pixels EXIT 1
    OUTPUT "--min-plane-pixels = -5 must be >= 3\n" NOT_OUTPUT "Options::"
    COMMAND planes --depth ${depth} --min-plane-pixels -5 --json ${cli_out}/x.json)
  vkslam_cli_test(NAME cli.normals_depth_scale EXIT 1 OUTPUT "--depth-scale = 0 must be"
    NOT_OUTPUT "NormalOptions"
    COMMAND normals --depth ${depth} --depth-scale 0 --out ${cli_out}/x.png)

  # Messages say what is wrong with an input (D11).
  vkslam_cli_test(NAME cli.normals_depth_is_a_directory EXIT 1 OUTPUT "--depth '.*' is a directory"
    COMMAND normals --depth ${pair} --out ${cli_out}/x.png)
  vkslam_cli_test(NAME cli.register_init_is_a_directory EXIT 1 OUTPUT "--init '.*' is a directory"
    COMMAND register ${bunny}/bun000.ply ${bunny}/bun000.ply --init ${bunny} --out ${cli_out}/x.txt)
  vkslam_cli_test(NAME cli.eval_gt_is_a_directory EXIT 1 OUTPUT "'.*tum_fr1_xyz' is a directory"
    COMMAND eval ate --gt ${pair} --est ${gt})
  vkslam_cli_test(NAME cli.eval_empty_gt EXIT 1 OUTPUT "--gt '.*groundtruth.txt' is empty"
    COMMAND eval ate --gt ${fixtures}/empty_gt/groundtruth.txt --est ${gt})
  vkslam_cli_test(NAME cli.odometry_frame_error_names_the_frame EXIT 1
    OUTPUT "frame 0 \\(colour '.*bad_frame/rgb.txt', depth '.*1305031102.160407.png'"
    ABSENT ${cli_out}/bad_frame.txt
    COMMAND odometry ${fixtures}/bad_frame --backend cpu --out ${cli_out}/bad_frame.txt)

  # eval prints the association and refuses a degenerate one (D12): an estimate shifted by
  # 5000 s with --max-dt 1e9 matches every pose to the last ground-truth pose.
  vkslam_cli_test(NAME cli.eval_degenerate_association EXIT 1
    OUTPUT "pairs [0-9]+  distinct ground-truth poses 1.*degenerate association"
    COMMAND eval rpe --gt ${gt} --est ${fixtures}/rpy_shifted_5000s.txt --max-dt 1e9)
endif()
