// Umbrella header: everything a mapping application needs from vkslam.
#pragma once

#include "vkslam/engine/context.h"
#include "vkslam/engine/diagnostics.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/image_io.h"
#include "vkslam/host/plane_extraction.h"
#include "vkslam/host/ply_writer.h"
#include "vkslam/host/synthetic_scene.h"
#include "vkslam/host/trajectory.h"
#include "vkslam/host/trajectory_evaluation.h"
#include "vkslam/host/tum_dataset.h"
#include "vkslam/kernels/camera.h"
#include "vkslam/kernels/image.h"
#include "vkslam/kernels/normals.h"
#include "vkslam/kernels/planes.h"
#include "vkslam/kernels/pyramid.h"
