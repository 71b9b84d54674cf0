// vkslam-bench: machine limits, engine overhead, vkslam kernels on every backend and, when built
// with VKSLAM_BENCH_PEERS=ON, PCL and Open3D on the same frames, all in one run. The sections
// are bench/*_bench.cpp (bench.h); see README.md.
#include <cstdio>
#include <exception>

#include "bench.h"

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress stays in order with stderr when piped
  try {
    const vkslam::bench::Options options = vkslam::bench::ParseArgs(argc, argv);
    if (!options.dump_pcl_planes_dir.empty()) {
      return vkslam::bench::DumpPclPlanes(options.dump_pcl_planes_dir);
    }
    vkslam::bench::Bench bench(options);
    return bench.Run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vkslam-bench: %s\n", e.what());
    return 1;
  }
}
