// vkslam: command-line front end to the library (see commands.h for the subcommands): every
// subcommand's options, the parse, and the call of its Run*Command.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>

#include "cli_checks.h"
#include "commands.h"
#include "vkslam/engine/context.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/graph/pose_graph_optimizer.h"
#include "vkslam/host/registration/icp_registration.h"
#include "vkslam/kernels/icp/icp_terms.h"
#include "vkslam/kernels/rgbd/rgbd_alignment.h"
#include "vkslam/kernels/search/correspondences.h"

namespace vkslam {
namespace tools {

std::string IntrinsicsText(const PinholeIntrinsics& intrinsics) {
  char text[128];
  std::snprintf(text, sizeof(text), "%g,%g,%g,%g", intrinsics.fx, intrinsics.fy, intrinsics.cx,
                intrinsics.cy);
  return text;
}

namespace {

CLI::App* AddDevicesCommand(CLI::App* app) {
  return app->add_subcommand(
      "devices", "List the Vulkan devices and the backend Backend::kAuto would choose");
}

// The depth-image input of `normals` and `planes`, and the backend.
void AddDepthImageOptions(CLI::App* command, std::string* depth_path, std::string* intrinsics,
                          float* depth_scale, std::string* backend) {
  command->add_option("--depth", *depth_path, "16-bit greyscale depth PNG (e.g. TUM)")->required();
  command->add_option("--intrinsics", *intrinsics,
                      "Pinhole intrinsics fx,fy,cx,cy in pixels (default: TUM freiburg1, " +
                          IntrinsicsText(TumFreiburg1Intrinsics()) + ")");
  command
      ->add_option("--depth-scale", *depth_scale,
                   "Depth PNG units per metre (TUM/Kinect: 5000; many others: 1000)")
      ->capture_default_str();
  command
      ->add_option("--backend", *backend,
                   Alternatives<Backend>() + "; auto defers to VKSLAM_BACKEND when that is set")
      ->capture_default_str()
      ->check(CLI::IsMember(EnumNameList<Backend>()));
}

CLI::App* AddNormalsCommand(CLI::App* app, NormalsArgs* args) {
  CLI::App* command = app->add_subcommand(
      "normals", "Estimate per-pixel normals of a 16-bit depth PNG and write a colour normal map");
  AddDepthImageOptions(command, &args->depth_path, &args->intrinsics, &args->depth_scale,
                       &args->backend);
  command
      ->add_option("--method", args->method,
                   "cross: cross product of central differences; pca: covariance of a window")
      ->capture_default_str();
  command->add_option("--window", args->window, "pca window side: 3, 5 or 7")
      ->capture_default_str();
  command
      ->add_option("--max-jump", args->max_jump,
                   "Reject a neighbour when |z_n - z_c| > max-jump * z_c (relative)")
      ->capture_default_str();
  command->add_option("--out", args->out_path, "Colour normal-map PNG to write")
      ->capture_default_str();
  command->add_option("--ply", args->ply_path,
                      "Also write the valid points with normals and curvature as binary PLY");
  command
      ->add_option("--repeat", args->repeat,
                   "Time N runs after one warm-up and report the median (1: one cold run)")
      ->capture_default_str();
  return command;
}

CLI::App* AddPlanesCommand(CLI::App* app, PlanesArgs* args) {
  CLI::App* command = app->add_subcommand(
      "planes", "Extract planes from a 16-bit depth PNG; write labels, an overlay and JSON");
  AddDepthImageOptions(command, &args->depth_path, &args->intrinsics, &args->depth_scale,
                       &args->backend);
  command->add_option("--rgb", args->rgb_path,
                      "Colour PNG registered to the depth, same size (overlay background; "
                      "default: a grey rendering of the depth)");
  command
      ->add_option("--min-plane-pixels", args->min_plane_pixels,
                   "Drop planes with fewer pixels (>= 3)")
      ->capture_default_str();
  command->add_option("--labels", args->labels_path,
                      "16-bit PNG of the label image (0 = no plane, k = planes[k-1])");
  command->add_option("--overlay", args->overlay_path,
                      "RGB PNG: background blended with one colour per plane, boundaries darker");
  command->add_option("--json", args->json_path, "JSON: frame, planes, normal modes, stage_ms");
  return command;
}

CLI::App* AddEvalCommand(CLI::App* app, EvalArgs* args) {
  CLI::App* command = app->add_subcommand(
      "eval", "Trajectory accuracy against ground truth (TUM RGB-D benchmark definitions)");
  command->footer(
      "Prints how many pairs and distinct ground-truth poses were used; an association where "
      "the pairs use fewer distinct ground-truth poses than half their number is refused.");
  command->add_option("metric", args->metric, "ate (absolute trajectory error) or rpe (relative pose error)")
      ->required()
      ->check(CLI::IsMember({"ate", "rpe"}));
  command->add_option("--gt", args->ground_truth_path, "ground-truth TUM trajectory (timestamp tx ty tz qx qy qz qw)")
      ->required();
  command->add_option("--est", args->estimate_path, "estimated TUM trajectory, T_world_camera")->required();
  command->add_option("--json", args->json_path, "also write the statistics and per-pose errors as JSON");
  command->add_option("--plot", args->plot_path,
                      "PNG: top view of ground truth (green) and estimate (red; for ate aligned), "
                      "and the error over time (blue, grey line at the RMSE)");
  command->add_flag("--interpolate", args->interpolate,
                    "interpolate the ground truth at each estimate's timestamp (default: nearest "
                    "ground-truth pose, as the TUM tools)");
  command->add_option("--max-dt", args->max_time_difference_s,
                      "largest timestamp difference to a ground-truth pose, s")
      ->capture_default_str();
  command->add_option("--delta", args->delta, "rpe: interval between the poses compared")->capture_default_str();
  command->add_option("--delta-unit", args->delta_unit, "rpe: s (seconds) or f (frames)")
      ->capture_default_str()
      ->check(CLI::IsMember({"s", "f"}));
  return command;
}

// The options every command over a TUM RGB-D folder takes.
template <typename Args>
void AddTumFolderOptions(CLI::App* command, Args* args) {
  command->add_option("--backend", args->backend, Alternatives<Backend>())
      ->capture_default_str()
      ->check(CLI::IsMember(EnumNameList<Backend>()));
  command->add_option(
      "--associations", args->associations_path,
      "associations file (t_rgb rgb t_depth depth); default: pair rgb.txt and depth.txt");
  command->add_option("--intrinsics", args->intrinsics, "fx,fy,cx,cy (default: TUM freiburg1)");
  command->add_option("--depth-scale", args->depth_scale, "depth units per metre")
      ->capture_default_str();
}

CLI::App* AddOdometryCommand(CLI::App* app, OdometryArgs* args) {
  CLI::App* command = app->add_subcommand(
      "odometry", "Dense RGB-D odometry over a TUM RGB-D folder (rgb.txt, depth.txt)");
  command->footer(
      "With a groundtruth.txt in the folder, ATE and RPE are printed; the file is read before "
      "the run, and a bad or empty one gives a warning and no evaluation. A metric the data "
      "cannot give (too few matched poses) is printed as unavailable, with the reason; neither "
      "changes the exit status (0).");
  command->add_option("folder", args->folder, "TUM RGB-D folder")->required();
  AddTumFolderOptions(command, args);
  command->add_option("--out", args->out_path, "trajectory to write (TUM: timestamp tx ty tz qx qy qz qw, T_world_camera)")
      ->required();
  command->add_option("--mode", args->mode, Alternatives<AlignmentTerms>())
      ->capture_default_str()
      ->check(CLI::IsMember(EnumNameList<AlignmentTerms>()));
  command->add_option("--levels", args->levels, "pyramid levels")->capture_default_str();
  command->add_option("--max-frames", args->max_frames, "stop after this many frames (0: all; >= 0)")
      ->capture_default_str();
  command->add_option("--json", args->json_path, "per-frame statistics as JSON");
  command->add_flag("--bilateral", args->bilateral, "bilateral-filter the depth first");
  return command;
}

CLI::App* AddSlamCommand(CLI::App* app, SlamArgs* args) {
  CLI::App* command = app->add_subcommand(
      "slam", "RGB-D SLAM over a TUM RGB-D folder: odometry, loop closure, pose graph");
  command->footer(
      "Loops are looked for among keyframes at least 3 s older, near in pose under the drift "
      "the path allows and alike in appearance, verified by dense alignment both ways, and "
      "added to the keyframe graph, which is re-optimised (Ceres) on a worker thread. With a "
      "groundtruth.txt in the folder, ATE and RPE are printed for the odometry alone and with "
      "loop closure, and every accepted loop is checked against it.");
  command->add_option("folder", args->folder, "TUM RGB-D folder")->required();
  AddTumFolderOptions(command, args);
  command
      ->add_option("--out", args->out_path,
                   "trajectory to write (TUM: timestamp tx ty tz qx qy qz qw, T_world_camera), "
                   "every frame, after loop closure")
      ->required();
  command->add_option("--graph", args->graph_path, "write the keyframe pose graph (g2o)");
  command->add_option("--odometry-out", args->odometry_path,
                      "also write the odometry-only trajectory (TUM)");
  command->add_option("--json", args->json_path, "summary and every verified loop as JSON");
  command->add_option("--mode", args->mode, Alternatives<AlignmentTerms>())
      ->capture_default_str()
      ->check(CLI::IsMember(EnumNameList<AlignmentTerms>()));
  command
      ->add_option("--max-frames", args->max_frames, "stop after this many frames (0: all; >= 0)")
      ->capture_default_str();
  command->add_flag("--no-loop-closure", args->no_loop_closure, "odometry and keyframe graph only");
  command->add_flag("--foreground", args->foreground,
                    "loop closure on the tracking thread (same result, no worker thread)");
  return command;
}

CLI::App* AddFuseCommand(CLI::App* app, FuseArgs* args) {
  CLI::App* command = app->add_subcommand(
      "fuse", "TSDF fusion of a TUM RGB-D folder at known poses: a coloured mesh and its picture");
  command->footer(
      "Each frame is fused at the trajectory's pose interpolated at its colour timestamp (frames "
      "without one within 0.02 s are skipped and counted). The mesh (binary PLY: positions, "
      "normals, colours, triangles) is the zero crossing of the TSDF; the picture ray-casts the "
      "volume from 0.5 m behind the first fused pose, shaded by normals. CPU backend only for "
      "now.");
  command->add_option("folder", args->folder, "TUM RGB-D folder")->required();
  AddTumFolderOptions(command, args);
  command
      ->add_option("--trajectory", args->trajectory_path,
                   "TUM trajectory (T_world_camera), e.g. groundtruth.txt or vkslam slam's --out")
      ->required();
  command->add_option("--mesh", args->mesh_path, "mesh to write (binary PLY)")->required();
  command->add_option("--picture", args->picture_path,
                      "PNG picture of the mesh (default: the mesh's path with .png)");
  command->add_option("--voxel", args->voxel, "voxel size, metres")->capture_default_str();
  command->add_option("--trunc", args->truncation, "truncation distance, metres (>= --voxel)")
      ->capture_default_str();
  command->add_option("--max-depth", args->max_depth, "depths beyond this are not fused, metres")
      ->capture_default_str();
  command
      ->add_option("--max-blocks", args->max_blocks,
                   "memory budget in blocks of 8^3 voxels (10 KiB each)")
      ->capture_default_str();
  command
      ->add_option("--max-frames", args->max_frames, "stop after this many frames (0: all; >= 0)")
      ->capture_default_str();
  command->add_option("--every", args->every, "fuse every k-th frame")->capture_default_str();
  return command;
}

CLI::App* AddRegisterCommand(CLI::App* app, RegisterArgs* a) {
  CLI::App* c = app->add_subcommand(
      "register", "Align SOURCE to TARGET by ICP (point clouds: .ply .pcd .bin (KITTI) .xyz)");
  c->footer(
      "Non-finite points (missing points of organized clouds) are dropped, with a note.\n"
      "Exit status: 0 result written; 1 error (nothing written); 2 registration failed (nothing "
      "written, existing files kept); 3 not credible: fitness below --min-fitness, or inlier "
      "RMSE above 5% of the target's extent (outputs written, with a warning).");
  c->add_option("source", a->source_path, "cloud to move")->required();
  c->add_option("target", a->target_path, "cloud to align to")->required();
  c->add_option("--method", a->method, Alternatives<RegistrationMethod>())
      ->capture_default_str()
      ->check(CLI::IsMember(EnumNameList<RegistrationMethod>()));
  c->add_option("--init", a->init_path, "initial T_target_source (4x4 row-major text)");
  c->add_option("--reference", a->reference_path,
                "known T_target_source (4x4 row-major): print the result's error against it");
  c->add_option("--out", a->out_path, "where to write T_target_source (4x4 row-major)")
      ->required();
  c->add_option("--aligned", a->aligned_path, "write the source, transformed, as PLY");
  c->add_option("--json", a->json_path, "report (result, per-scale statistics) as JSON");
  c->add_option("--backend", a->backend, Alternatives<Backend>())
      ->capture_default_str()
      ->check(CLI::IsMember(EnumNameList<Backend>()));
  c->add_option("--voxel", a->voxels,
                "voxel size per scale in metres, coarsest first (e.g. --voxel 0.04 0.02); "
                "0 keeps the cloud; default (with no --max-distance either): two scales adapted to the "
                "clouds' spacing and extent (SuggestRegistrationScales), printed");
  c->add_option("--max-distance", a->distances,
                "largest correspondence distance per scale (m); default 3 x voxel, or 0.05");
  c->add_option("--max-iterations", a->max_iterations, "ICP iterations per scale")
      ->capture_default_str();
  c->add_option("--loss", a->loss, internal::JoinAlternatives(NamesOf(kIcpLosses)))
      ->capture_default_str()
      ->check(CLI::IsMember(NamesOf(kIcpLosses)));
  c->add_option("--loss-scale", a->loss_scale, "robust loss scale (m; GICP: Mahalanobis); 0: auto");
  c->add_option("--correspondence", a->correspondence, Alternatives<CorrespondenceMode>())
      ->capture_default_str()
      ->check(CLI::IsMember(EnumNameList<CorrespondenceMode>()));
  c->add_option("--trim", a->trim, "drop this fraction of the farthest pairs, [0, 1)");
  c->add_option("--median-factor", a->median_factor, "drop pairs beyond this x median distance");
  c->add_option("--max-normal-angle", a->max_normal_angle, "drop pairs whose normals differ more (deg)");
  c->add_option("--max-intensity-difference", a->max_intensity_difference,
                "--correspondence compatible: largest intensity (or colour luminance, [0, 1]) "
                "difference of a pair");
  c->add_option("--min-fitness", a->min_fitness,
                "below this fitness (fraction of source points paired) the result is reported "
                "as not credible, exit status 3")
      ->capture_default_str();
  c->add_flag("--mesh", a->target_mesh,
              "TARGET is a PLY mesh (element face): pairs are Embree ray casts along the source "
              "normals (normal shooting onto the surface); methods p2l, p2p, affine");
  return c;
}

// `graph optimize`: the verb is a nested subcommand, so later verbs (e.g. a summary) fit beside it.
CLI::App* AddGraphCommand(CLI::App* app, GraphArgs* args, CLI::App** optimize) {
  CLI::App* graph = app->add_subcommand("graph", "Pose graphs (g2o files)");
  graph->require_subcommand(1);
  CLI::App* command = graph->add_subcommand(
      "optimize", "Optimise a g2o pose graph on Ceres and write it back as g2o");
  command->footer(
      "Prints nodes, edges, the initial and final Ceres cost, the SE-Sync objective (the one "
      "the published global optima refer to), iterations and the time of each stage.");
  command
      ->add_option("graph", args->in_path,
                   "g2o file (VERTEX_SE3:QUAT / EDGE_SE3:QUAT or "
                   "VERTEX_SE2 / EDGE_SE2, FIX)")
      ->required();
  command->add_option("--out", args->out_path, "g2o file to write with the optimised poses");
  command->add_option("--json", args->json_path, "also write the statistics as JSON");
  command
      ->add_option("--init", args->init,
                   "chordal: chordal relaxation of the rotations, then the translations; "
                   "odometry: the file's poses (chained odometry where it has none)")
      ->capture_default_str()
      ->check(CLI::IsMember(EnumNameList<PoseGraphInit>()));
  command
      ->add_option("--weighting", args->weighting,
                   "full: the g2o information matrices; isotropic: SE-Sync's weights kappa, "
                   "tau (its objective, that of the published optima)")
      ->capture_default_str()
      ->check(CLI::IsMember(EnumNameList<PoseGraphWeighting>()));
  command
      ->add_option("--loop-loss", args->loop_loss,
                   "robust loss on loop edges: none or cauchy (false loops lose their pull)")
      ->capture_default_str()
      ->check(CLI::IsMember(EnumNameList<PoseGraphLoss>()));
  command
      ->add_option("--loop-loss-scale", args->loop_loss_scale,
                   "cauchy: scale c of the whitened residual")
      ->capture_default_str();
  command->add_option("--max-iterations", args->max_iterations, "Levenberg-Marquardt iterations")
      ->capture_default_str();
  command->add_option("--threads", args->threads, "Ceres threads")->capture_default_str();
  *optimize = command;
  return graph;
}

}  // namespace
}  // namespace tools
}  // namespace vkslam

int main(int argc, char** argv) {
  CLI::App app("vkslam: SLAM kernels on Vulkan compute with an OpenMP CPU twin", "vkslam");
  // At most one subcommand, so an unknown word is reported as such rather than as a missing
  // subcommand; none at all is checked after parsing.
  app.require_subcommand(0, 1);
  CLI::App* devices = vkslam::tools::AddDevicesCommand(&app);
  vkslam::tools::NormalsArgs normals_args;
  CLI::App* normals = vkslam::tools::AddNormalsCommand(&app, &normals_args);
  vkslam::tools::PlanesArgs planes_args;
  CLI::App* planes = vkslam::tools::AddPlanesCommand(&app, &planes_args);
  vkslam::tools::EvalArgs eval_args;
  CLI::App* eval = vkslam::tools::AddEvalCommand(&app, &eval_args);
  vkslam::tools::OdometryArgs odometry_args;
  CLI::App* odometry = vkslam::tools::AddOdometryCommand(&app, &odometry_args);
  vkslam::tools::SlamArgs slam_args;
  CLI::App* slam = vkslam::tools::AddSlamCommand(&app, &slam_args);
  vkslam::tools::FuseArgs fuse_args;
  CLI::App* fuse = vkslam::tools::AddFuseCommand(&app, &fuse_args);
  vkslam::tools::RegisterArgs register_args;
  CLI::App* register_command = vkslam::tools::AddRegisterCommand(&app, &register_args);
  vkslam::tools::GraphArgs graph_args;
  CLI::App* graph_optimize = nullptr;
  vkslam::tools::AddGraphCommand(&app, &graph_args, &graph_optimize);

  try {
    app.parse(argc, argv);
    if (app.get_subcommands().empty())
      throw CLI::RequiredError(
          "A subcommand (devices, normals, planes, eval, odometry, slam, fuse, register, graph)");
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  try {
    if (devices->parsed()) return vkslam::tools::RunDevicesCommand();
    if (normals->parsed()) return vkslam::tools::RunNormalsCommand(normals_args);
    if (planes->parsed()) return vkslam::tools::RunPlanesCommand(planes_args);
    if (eval->parsed()) return vkslam::tools::RunEvalCommand(eval_args);
    if (odometry->parsed()) return vkslam::tools::RunOdometryCommand(odometry_args);
    if (slam->parsed()) return vkslam::tools::RunSlamCommand(slam_args);
    if (fuse->parsed()) return vkslam::tools::RunFuseCommand(fuse_args);
    if (register_command->parsed()) return vkslam::tools::RunRegisterCommand(register_args);
    if (graph_optimize->parsed()) return vkslam::tools::RunGraphCommand(graph_args);
  } catch (const vkslam::Error& e) {
    std::cerr << "vkslam: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "vkslam: error: unexpected failure: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
