// vkslam: command-line front end to the library (see commands.h for the subcommands).
#include <exception>
#include <iostream>

#include <CLI/CLI.hpp>

#include "commands.h"
#include "vkslam/engine/error.h"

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
  vkslam::tools::RegisterArgs register_args;
  CLI::App* register_command = vkslam::tools::AddRegisterCommand(&app, &register_args);

  try {
    app.parse(argc, argv);
    if (app.get_subcommands().empty()) throw CLI::RequiredError("A subcommand (devices, normals, planes, eval, odometry, register)");
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  try {
    if (devices->parsed()) return vkslam::tools::RunDevicesCommand();
    if (normals->parsed()) return vkslam::tools::RunNormalsCommand(normals_args);
    if (planes->parsed()) return vkslam::tools::RunPlanesCommand(planes_args);
    if (eval->parsed()) return vkslam::tools::RunEvalCommand(eval_args);
    if (odometry->parsed()) return vkslam::tools::RunOdometryCommand(odometry_args);
    if (register_command->parsed()) return vkslam::tools::RunRegisterCommand(register_args);
  } catch (const vkslam::Error& e) {
    std::cerr << "vkslam: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "vkslam: error: unexpected failure: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
