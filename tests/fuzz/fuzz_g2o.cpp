// libFuzzer target: ParseG2o (host/graph/g2o_file.h) on arbitrary bytes. Only vkslam::Error may
// escape; a graph that comes back passes Validate(): finite poses with rotations, planar in 2D,
// edges between existing nodes with positive definite information, one connected piece.
#include <cstddef>
#include <cstdint>
#include <string>

#include "vkslam/engine/error.h"
#include "vkslam/host/graph/g2o_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const vkslam::PoseGraph graph =
        vkslam::ParseG2o(std::string(reinterpret_cast<const char*>(data), size), "fuzz.g2o");
    if (!graph.Problem().empty() || graph.nodes().empty()) __builtin_trap();
    for (const vkslam::PoseGraphEdge& edge : graph.edges()) {
      if (graph.NodeIndex(edge.from_id) < 0 || graph.NodeIndex(edge.to_id) < 0) __builtin_trap();
    }
  } catch (const vkslam::Error&) {
  }
  return 0;
}
