#!/usr/bin/env bash
# The main job on bundled data: installs what vkslam needs, builds, estimates normals on a
# bundled TUM frame with both methods, extracts its planes (label image, colour overlay on the
# RGB frame, JSON plane list), tracks the bundled frame pair with RGB-D odometry, registers two
# bundled Stanford bunny scans by ICP, writes the results to demo-out/, then runs a short
# benchmark. With --peers it also installs PCL and Open3D (about 470 Debian packages, 1.6 GB)
# and the benchmark compares against them.
# Usage: tools/demo.sh [--peers]
set -euo pipefail
cd "$(dirname "$0")/.."
peers=OFF
case "${1:-}" in
  "") ;;
  --peers) peers=ON ;;
  *) echo "usage: tools/demo.sh [--peers]   (unknown option '$1')" >&2; exit 2 ;;
esac
source tools/install_deps.sh
if [[ $peers == ON ]]; then vkslam_install_deps --peers; else vkslam_install_deps; fi

cmake -S . -B build/demo -DCMAKE_BUILD_TYPE=Release -DVKSLAM_BENCH_PEERS=$peers \
  -DVKSLAM_BUILD_TESTS=OFF
cmake --build build/demo -j"$(nproc)" --target vkslam_cli vkslam_bench

frame=tests/data/tum_fr1_xyz/depth/1305031102.262886.png
mkdir -p demo-out
./build/demo/tools/vkslam devices
for method in cross pca; do
  ./build/demo/tools/vkslam normals --depth "$frame" --intrinsics 517.3,516.5,318.6,255.3 \
    --depth-scale 5000 --method "$method" --window 5 --repeat 20 \
    --out "demo-out/normals_$method.png" --ply "demo-out/points_$method.ply"
done
./build/demo/tools/vkslam planes --depth "$frame" --rgb tests/data/tum_fr1_xyz/rgb/1305031102.275326.png \
  --intrinsics 517.3,516.5,318.6,255.3 --depth-scale 5000 --labels demo-out/plane_labels.png \
  --overlay demo-out/planes_overlay.png --json demo-out/planes.json
./build/demo/tools/vkslam odometry tests/data/tum_fr1_xyz --out demo-out/trajectory.txt \
  --mode hybrid --json demo-out/odometry.json
./build/demo/tools/vkslam register tests/data/stanford_bunny/bun045.ply \
  tests/data/stanford_bunny/bun000.ply --method p2l \
  --init tests/data/stanford_bunny/bun045_to_bun000_init.txt \
  --reference tests/data/stanford_bunny/bun045_to_bun000_truth.txt \
  --voxel 0.005 0.002 0 --max-distance 0.03 0.008 0.003 \
  --out demo-out/bunny_T.txt --aligned demo-out/bunny_aligned.ply --json demo-out/bunny.json
echo "vkslam demo: normal maps in demo-out/normals_cross.png and demo-out/normals_pca.png," \
  "planes in demo-out/planes_overlay.png (labels: plane_labels.png, list: planes.json)," \
  "the pair's trajectory in demo-out/trajectory.txt," \
  "the bunny scan registration in demo-out/bunny_T.txt (aligned cloud: bunny_aligned.ply)"
./build/demo/bench/vkslam-bench --quick --json demo-out/bench.json
