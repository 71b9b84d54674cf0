// RGB-D SLAM: odometry on the caller's thread, loop closure and graph optimisation on a worker
// (rgbd_slam.h).
#include "vkslam/host/slam/rgbd_slam.h"

#include <chrono>
#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/host/slam/keyframe_images.h"
#include "vkslam/kernels/core/rigid_transform.h"

namespace vkslam {
namespace {

double Milliseconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since)
      .count();
}

// What the tracker hands the worker for one keyframe.
struct KeyframeJob {
  int id = 0;
  double timestamp_s = 0.0;
  KeyframeImages images;
  Eigen::Isometry3d T_previous_this = Eigen::Isometry3d::Identity();  // unused for id 0
  Matrix6d information = Matrix6d::Identity();
  Eigen::Vector3d angular_velocity_deg_s = Eigen::Vector3d::Zero();
};

// Where a frame's pose comes from.
struct FrameLink {
  double timestamp_s = 0.0;
  int keyframe_id = 0;
  Eigen::Isometry3d T_frame_keyframe = Eigen::Isometry3d::Identity();
};

}  // namespace

PoseGraphOptimizerOptions RgbdSlamOptions::DefaultSlamGraphOptions() {
  PoseGraphOptimizerOptions o;
  o.init = PoseGraphInit::kOdometry;  // warm start from the current estimate
  o.weighting = PoseGraphWeighting::kFull;
  o.loop_loss = PoseGraphLoss::kCauchy;
  o.max_iterations = 50;
  return o;
}

ContextOptions RgbdSlamOptions::QuietContext() {
  ContextOptions o;
  o.quiet = true;
  return o;
}

std::string RgbdSlamOptions::Validate() const {
  return FieldCheck("RgbdSlamOptions")
      .Nested("odometry", odometry.Validate())
      .Nested("loop", loop.Validate())
      .Nested("graph", graph.Validate())
      .Positive("odometry_sigma_m", odometry_sigma_m)
      .Positive("odometry_sigma_deg", odometry_sigma_deg)
      .Positive("untracked_sigma_m", untracked_sigma_m)
      .Positive("untracked_sigma_deg", untracked_sigma_deg)
      .InRange("loop_keyframe_stride", loop_keyframe_stride, 1, 1000000)
      .Nested("loop_context", loop_context.Validate())
      .problem();
}

struct RgbdSlam::Impl {
  Impl(Context& context, const PinholeIntrinsics& k, const RgbdSlamOptions& o)
      : tracking_context(context), intrinsics(k), options(o), odometry(context, k, o.odometry) {
    ThrowIfInvalid(o.Validate());
    if (o.background) {
      worker_context.emplace(context.backend(), o.loop_context);
      loop_alignment.emplace(*worker_context);
      worker = std::thread([this] { WorkerLoop(); });
    } else {
      loop_alignment.emplace(context);
    }
  }

  ~Impl() {
    if (worker.joinable()) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        stop = true;
      }
      wake.notify_all();
      worker.join();
    }
  }

  // A frame's pose from the optimised keyframe poses; keyframes the worker has not reached yet
  // follow the last one it has.
  Eigen::Isometry3d Pose(const FrameLink& f,
                         const std::vector<Eigen::Isometry3d>& published) const {
    const size_t k = size_t(f.keyframe_id);
    Eigen::Isometry3d T_world_keyframe;
    if (k < published.size()) {
      T_world_keyframe = published[k];
    } else if (published.empty()) {
      T_world_keyframe = keyframe_odometry[k];
    } else {
      const size_t last = published.size() - 1;
      T_world_keyframe = published[last] * keyframe_odometry[last].inverse() * keyframe_odometry[k];
    }
    return T_world_keyframe * f.T_frame_keyframe.inverse();
  }

  Context& LoopContext() { return worker_context ? *worker_context : tracking_context; }

  // --- tracker side ---
  void Hand(KeyframeJob job) {
    if (!options.background) {
      Process(job);
      return;
    }
    {
      std::lock_guard<std::mutex> lock(mutex);
      queue.push_back(std::move(job));
    }
    wake.notify_all();
  }

  void RethrowWorkerError() {
    std::lock_guard<std::mutex> lock(mutex);
    if (worker_error) {
      std::exception_ptr e = worker_error;
      worker_error = nullptr;
      std::rethrow_exception(e);
    }
  }

  // --- worker side (or the caller's thread without background) ---
  void WorkerLoop() {
    for (;;) {
      KeyframeJob job;
      {
        std::unique_lock<std::mutex> lock(mutex);
        wake.wait(lock, [this] { return stop || !queue.empty(); });
        if (stop) return;
        job = std::move(queue.front());
        queue.pop_front();
        busy = true;
      }
      try {
        Process(job);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!worker_error) worker_error = std::current_exception();
      }
      {
        std::lock_guard<std::mutex> lock(mutex);
        busy = false;
      }
      idle.notify_all();
    }
  }

  void Process(const KeyframeJob& job) {
    const auto start = std::chrono::steady_clock::now();
    LoopKeyframe keyframe;
    keyframe.id = job.id;
    keyframe.timestamp_s = job.timestamp_s;
    keyframe.angular_velocity_deg_s = job.angular_velocity_deg_s;
    if (job.id == 0) {
      graph.AddNode(0, Eigen::Isometry3d::Identity());
    } else {
      const LoopKeyframe& previous = history.back();
      keyframe.T_world_keyframe = previous.T_world_keyframe * job.T_previous_this;
      keyframe.path_m = previous.path_m + job.T_previous_this.translation().norm();
      keyframe.path_deg = previous.path_deg + RotationAngleDeg(job.T_previous_this.rotation());
      graph.AddNode(job.id, keyframe.T_world_keyframe);
      PoseGraphEdge edge;
      edge.from_id = job.id - 1;
      edge.to_id = job.id;
      edge.T_from_to = job.T_previous_this;
      edge.information = job.information;
      graph.AddEdge(edge);
    }
    if (options.loop_closure) {  // without loop closure no images are kept
      keyframe.signature = ComputeKeyframeSignature(job.images.rgb, job.images.depth,
                                                    options.odometry.frame.depth_scale);
    }
    std::vector<SlamLoop> tried;
    if (options.loop_closure && job.id % options.loop_keyframe_stride == 0) {
      const std::vector<LoopCandidate> candidates =
          FindLoopCandidates(history, keyframe, options.loop);
      if (!candidates.empty()) {
        const RgbdFrameOptions frame_options = LoopFrameOptions(job.images);
        const RgbdFrame query(LoopContext(), job.images.rgb, job.images.depth,
                              job.images.intrinsics, frame_options);
        for (const LoopCandidate& c : candidates) {
          const auto verify_start = std::chrono::steady_clock::now();
          const KeyframeImages& old = images[size_t(c.id)];
          const RgbdFrame reference(LoopContext(), old.rgb, old.depth, old.intrinsics,
                                    frame_options);
          SlamLoop loop;
          loop.candidate_id = c.id;
          loop.query_id = job.id;
          loop.candidate_timestamp_s = history[size_t(c.id)].timestamp_s;
          loop.query_timestamp_s = job.timestamp_s;
          loop.candidate = c;
          loop.verification = VerifyLoop(*loop_alignment, reference, query, c, options.loop);
          loop.verify_ms = Milliseconds(verify_start);
          if (loop.verification.accepted) {
            PoseGraphEdge edge;
            edge.from_id = c.id;
            edge.to_id = job.id;
            edge.T_from_to = loop.verification.T_candidate_query;
            edge.information = loop.verification.information;
            graph.AddEdge(edge);
          }
          tried.push_back(loop);
        }
      }
    }
    history.push_back(keyframe);
    images.push_back(job.images);
    const double loop_ms = Milliseconds(start);
    bool accepted = false;
    for (const SlamLoop& l : tried) accepted = accepted || l.verification.accepted;
    double optimise_ms = 0.0;
    if (accepted) optimise_ms = Optimise();
    std::lock_guard<std::mutex> lock(mutex);
    for (const SlamLoop& l : tried) {
      loops.push_back(l);
      ++stats.candidates;
      stats.accepted += l.verification.accepted ? 1 : 0;
    }
    ++stats.keyframes;
    stats.loop_ms += loop_ms;
    stats.optimise_ms += optimise_ms;
    published.resize(history.size());
    for (size_t i = 0; i < history.size(); ++i) published[i] = history[i].T_world_keyframe;
    published_graph = graph;
  }

  RgbdFrameOptions LoopFrameOptions(const KeyframeImages& images) const {
    return WideBaselineFrameDefaults(images.rgb.width, images.rgb.height, options.odometry.frame);
  }

  // Optimises the graph from its current poses; returns the milliseconds it took.
  double Optimise() {
    const auto start = std::chrono::steady_clock::now();
    const PoseGraphOptimizationResult r = OptimizePoseGraph(graph, options.graph);
    if (r.termination != PoseGraphTermination::kFailed) {
      graph = r.graph;
      for (size_t i = 0; i < history.size(); ++i) {
        history[i].T_world_keyframe = graph.nodes()[i].T_world_node;
      }
    }
    std::lock_guard<std::mutex> lock(mutex);
    ++stats.optimisations;
    return Milliseconds(start);
  }

  Context& tracking_context;
  PinholeIntrinsics intrinsics;
  RgbdSlamOptions options;
  RgbdOdometry odometry;
  std::optional<Context> worker_context;
  std::optional<DenseRgbdAlignment> loop_alignment;

  // Tracker state.
  std::vector<FrameLink> frames;
  std::vector<Eigen::Isometry3d> keyframe_odometry;  // T_world_keyframe by the odometry alone
  Eigen::Vector3d angular_velocity_deg_s = Eigen::Vector3d::Zero();  // of the last frame

  // Worker state (touched by the worker only, or by the caller while the worker is idle).
  PoseGraph graph{3};
  std::vector<LoopKeyframe> history;
  std::vector<KeyframeImages> images;

  // Shared, under `mutex`.
  mutable std::mutex mutex;
  std::condition_variable wake, idle;
  std::deque<KeyframeJob> queue;
  bool stop = false;
  bool busy = false;
  std::exception_ptr worker_error;
  std::vector<Eigen::Isometry3d> published;  // optimised keyframe poses, index = id
  PoseGraph published_graph{3};
  std::vector<SlamLoop> loops;
  SlamStats stats;
  std::thread worker;
};

RgbdSlam::RgbdSlam(Context& context, const PinholeIntrinsics& intrinsics,
                   const RgbdSlamOptions& options)
    : impl_(std::make_unique<Impl>(context, intrinsics, options)) {}

RgbdSlam::~RgbdSlam() = default;

SlamFrameResult RgbdSlam::Track(const RgbImage& rgb, const DepthImageU16& depth,
                                double timestamp_s) {
  Impl& m = *impl_;
  m.RethrowWorkerError();
  SlamFrameResult result;
  result.odometry = m.odometry.Track(rgb, depth, timestamp_s);
  const OdometryFrameResult& o = result.odometry;
  if (!o.first) {  // the rotation from the previous frame, as a rate in this camera's frame
    const Trajectory& poses = m.odometry.trajectory();
    const StampedPose& previous = poses[poses.size() - 2];
    const Eigen::AngleAxisd turn(
        (o.T_world_camera.rotation().transpose() * previous.T_world_camera.rotation()).transpose());
    m.angular_velocity_deg_s =
        turn.axis() * (turn.angle() * 180.0 / M_PI) / (timestamp_s - previous.timestamp_s);
  }
  FrameLink link;
  link.timestamp_s = timestamp_s;
  if (o.new_keyframe) {
    KeyframeJob job;
    job.id = int(m.keyframe_odometry.size());
    job.timestamp_s = timestamp_s;
    job.angular_velocity_deg_s = m.angular_velocity_deg_s;
    if (m.options.loop_closure) {
      job.images =
          HalfResolution(rgb, depth, m.intrinsics, m.options.odometry.frame.max_depth_jump_ratio);
    }
    if (job.id > 0) {
      job.T_previous_this = m.keyframe_odometry.back().inverse() * o.T_world_camera;
      job.information =
          o.tracked
              ? DiagonalInformation(m.options.odometry_sigma_m, m.options.odometry_sigma_deg)
              : DiagonalInformation(m.options.untracked_sigma_m, m.options.untracked_sigma_deg);
    }
    m.keyframe_odometry.push_back(o.T_world_camera);
    link.keyframe_id = job.id;
    m.Hand(std::move(job));
  } else {
    link.keyframe_id = int(m.keyframe_odometry.size()) - 1;
    link.T_frame_keyframe = o.T_frame_keyframe;
  }
  m.frames.push_back(link);
  result.keyframe_id = link.keyframe_id;
  std::vector<Eigen::Isometry3d> published;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    published = m.published;
  }
  result.T_world_camera = m.Pose(link, published);
  return result;
}

void RgbdSlam::Finish() {
  Impl& m = *impl_;
  if (m.worker.joinable()) {
    std::unique_lock<std::mutex> lock(m.mutex);
    m.idle.wait(lock, [&] { return (m.queue.empty() && !m.busy) || m.worker_error; });
  }
  m.RethrowWorkerError();
  // The worker is idle: its state may be read and changed here.
  bool any_loop = false;
  for (const PoseGraphEdge& e : m.graph.edges())
    any_loop = any_loop || e.kind() == PoseGraphEdgeKind::kLoop;
  if (any_loop) {
    m.Optimise();
    std::lock_guard<std::mutex> lock(m.mutex);
    for (size_t i = 0; i < m.history.size(); ++i) m.published[i] = m.history[i].T_world_keyframe;
    m.published_graph = m.graph;
  }
}

Trajectory RgbdSlam::trajectory() const {
  const Impl& m = *impl_;
  std::vector<Eigen::Isometry3d> published;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    published = m.published;
  }
  Trajectory out;
  out.reserve(m.frames.size());
  for (const FrameLink& f : m.frames) out.push_back({f.timestamp_s, m.Pose(f, published)});
  return out;
}

const Trajectory& RgbdSlam::odometry_trajectory() const { return impl_->odometry.trajectory(); }

PoseGraph RgbdSlam::graph() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->published_graph;
}

std::vector<SlamLoop> RgbdSlam::loops() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->loops;
}

SlamStats RgbdSlam::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->stats;
}

const RgbdSlamOptions& RgbdSlam::options() const { return impl_->options; }

const Context* RgbdSlam::loop_context() const {
  return impl_->worker_context ? &*impl_->worker_context : nullptr;
}

}  // namespace vkslam
