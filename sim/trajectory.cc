#include "sim/trajectory.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <queue>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "sim/random.h"

namespace floc::sim {
namespace {

using core::WrapAngle;

// The largest 4-connected component of walkable cells.
std::vector<int> MainComponent(const WalkGrid& g) {
  std::vector<int> comp(g.cells.size(), -1);
  std::vector<int> best;
  int id = 0;
  for (size_t s = 0; s < g.cells.size(); ++s) {
    if (!g.cells[s] || comp[s] >= 0) continue;
    std::vector<int> members = {static_cast<int>(s)};
    comp[s] = id;
    for (size_t k = 0; k < members.size(); ++k) {
      const int i = members[k], x = i % g.width, y = i / g.width;
      const int nb[4][2] = {{x + 1, y}, {x - 1, y}, {x, y + 1}, {x, y - 1}};
      for (const auto& q : nb) {
        if (!g.Walkable(q[0], q[1])) continue;
        const int j = q[1] * g.width + q[0];
        if (comp[j] < 0) comp[j] = id, members.push_back(j);
      }
    }
    if (members.size() > best.size()) best.swap(members);
    ++id;
  }
  std::sort(best.begin(), best.end());
  return best;
}

// Hand-held jitter: height wobble + bob, roll / pitch bias + AR(1).
class Jitter {
 public:
  Jitter(const JitterOptions& o, double ceiling, Rng& rng) : o_(o), rng_(rng) {
    h0_ = std::clamp(o.height_mean_m + rng.Normal() * o.height_sequence_sigma_m, 0.5,
                     std::max(0.6, ceiling - 0.3));
    rb_ = rng.Normal() * o.tilt_bias_sigma_rad;
    pb_ = rng.Normal() * o.tilt_bias_sigma_rad;
  }
  void Apply(double walked_m, CameraPose* c) {
    const double rho = 0.85, k = std::sqrt(1 - rho * rho);
    hn_ = rho * hn_ + k * o_.height_sigma_m * rng_.Normal();
    rn_ = rho * rn_ + k * o_.tilt_sigma_rad * rng_.Normal();
    pn_ = rho * pn_ + k * o_.tilt_sigma_rad * rng_.Normal();
    c->height = h0_ + hn_ + 0.01 * std::sin(walked_m * core::kTwoPi / 0.7);
    c->roll = std::clamp(rb_ + rn_, -o_.max_tilt_rad, o_.max_tilt_rad);
    c->pitch = std::clamp(pb_ + pn_, -o_.max_tilt_rad, o_.max_tilt_rad);
  }

 private:
  const JitterOptions& o_;
  Rng& rng_;
  double h0_ = 1.4, rb_ = 0, pb_ = 0, hn_ = 0, rn_ = 0, pn_ = 0;
};

void AddDrift(const DriftOptions& o, Rng& rng, std::vector<TrajectoryFrame>* frames) {
  const double scale_bias = o.enabled ? rng.Normal() * o.scale_bias_sigma : 0;
  const double yaw_per_m = o.enabled ? rng.Normal() * o.yaw_bias_per_m_sigma : 0;
  const double gyro = o.enabled ? rng.Normal() * o.yaw_bias_per_frame_sigma : 0;
  double scale_walk = 0;
  core::Pose2 odo;  // identity at frame 0
  for (size_t i = 0; i < frames->size(); ++i) {
    if (i > 0) {
      core::Pose2 r = core::RelativePose((*frames)[i - 1].camera.pose, (*frames)[i].camera.pose);
      if (o.enabled) {
        const double d = std::hypot(r.x, r.y);
        scale_walk += rng.Normal() * o.scale_walk_sigma;
        const double s = 1 + scale_bias + scale_walk;
        r.x = r.x * s + rng.Normal() * o.translation_noise * d;
        r.y = r.y * s + rng.Normal() * o.translation_noise * d;
        r.yaw = WrapAngle(r.yaw + yaw_per_m * d + gyro + rng.Normal() * o.yaw_noise_sigma);
      }
      odo = odo * r;
    }
    (*frames)[i].odometry = odo;
  }
}

std::string Name(int chunk, int view) {
  char buf[32];
  if (view < 0) {
    std::snprintf(buf, sizeof(buf), "%05d", chunk);
  } else {
    std::snprintf(buf, sizeof(buf), "%05d-%d", chunk, view);
  }
  return buf;
}

}  // namespace

const char* TrajectoryKindName(TrajectoryKind kind) {
  switch (kind) {
    case TrajectoryKind::kForward:
      return "f";
    case TrajectoryKind::kGeneral:
      return "g";
    case TrajectoryKind::kTour:
      return "t";
  }
  return "?";
}

absl::StatusOr<TrajectoryKind> ParseTrajectoryKind(const std::string& name) {
  if (name == "f") return TrajectoryKind::kForward;
  if (name == "g") return TrajectoryKind::kGeneral;
  if (name == "t") return TrajectoryKind::kTour;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown trajectory kind '", name,
                   "' (f: forward chunks, g: general chunks, t: long tours)"));
}

absl::Status JitterOptions::Validate() const {
  if (!(height_mean_m >= 0.3 && height_mean_m <= 3.0))
    return absl::InvalidArgumentError("JitterOptions.height_mean_m must be in [0.3, 3]");
  if (!(height_sequence_sigma_m >= 0 && height_sequence_sigma_m <= 0.5) ||
      !(height_sigma_m >= 0 && height_sigma_m <= 0.2))
    return absl::InvalidArgumentError(
        "JitterOptions height sigmas must be in [0, 0.5] / [0, 0.2] m");
  if (!(max_tilt_rad >= 0 && max_tilt_rad <= 1.0))
    return absl::InvalidArgumentError("JitterOptions.max_tilt_rad must be in [0, 1]");
  if (!(tilt_sigma_rad >= 0 && tilt_sigma_rad <= 0.5) ||
      !(tilt_bias_sigma_rad >= 0 && tilt_bias_sigma_rad <= 0.5))
    return absl::InvalidArgumentError("JitterOptions tilt sigmas must be in [0, 0.5] rad");
  return absl::OkStatus();
}

absl::Status DriftOptions::Validate() const {
  for (double v : {scale_bias_sigma, scale_walk_sigma, yaw_bias_per_m_sigma,
                   yaw_bias_per_frame_sigma, yaw_noise_sigma, translation_noise}) {
    if (!(v >= 0 && v <= 1))
      return absl::InvalidArgumentError("DriftOptions sigmas must be in [0, 1]");
  }
  return absl::OkStatus();
}

absl::Status TrajectoryOptions::Validate() const {
  if (frames < 4 || frames > 200000)
    return absl::InvalidArgumentError("TrajectoryOptions.frames must be in [4, 200000]");
  if (kind != TrajectoryKind::kTour && frames % 4 != 0)
    return absl::InvalidArgumentError(absl::StrCat(
        "TrajectoryOptions.frames must be a multiple of 4 for 4-frame chunks (got ", frames, ")"));
  if (!(step_m > 0 && step_m <= 1))
    return absl::InvalidArgumentError("TrajectoryOptions.step_m must be in (0, 1]");
  if (!(max_turn_rad > 0 && max_turn_rad <= 1.6))
    return absl::InvalidArgumentError("TrajectoryOptions.max_turn_rad must be in (0, 1.6]");
  if (auto s = jitter.Validate(); !s.ok()) return s;
  return drift.Validate();
}

std::vector<Eigen::Vector2d> PlanPath(const WalkGrid& g, const Eigen::Vector2d& a,
                                      const Eigen::Vector2d& b) {
  const Eigen::Vector2i ca = g.Cell(a), cb = g.Cell(b);
  if (!g.Walkable(ca.x(), ca.y()) || !g.Walkable(cb.x(), cb.y())) return {};
  const int W = g.width;
  const int start = ca.y() * W + ca.x(), goal = cb.y() * W + cb.x();
  std::vector<float> cost(g.cells.size(), 1e30f);
  std::vector<int> parent(g.cells.size(), -1);
  using Item = std::pair<float, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
  auto h = [&](int i) {
    const float dx = std::abs(i % W - cb.x()), dy = std::abs(i / W - cb.y());
    return std::max(dx, dy) + 0.41421356f * std::min(dx, dy);
  };
  cost[start] = 0;
  open.push({h(start), start});
  while (!open.empty()) {
    const auto [f, i] = open.top();
    open.pop();
    if (i == goal) break;
    if (f - h(i) > cost[i] + 1e-4f) continue;
    const int x = i % W, y = i / W;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        if (!dx && !dy) continue;
        if (!g.Walkable(x + dx, y + dy)) continue;
        if (dx && dy && (!g.Walkable(x + dx, y) || !g.Walkable(x, y + dy)))
          continue;  // no corner cutting
        const int j = (y + dy) * W + x + dx;
        const float c = cost[i] + ((dx && dy) ? 1.41421356f : 1.0f);
        if (c < cost[j]) cost[j] = c, parent[j] = i, open.push({c + h(j), j});
      }
    }
  }
  if (parent[goal] < 0 && goal != start) return {};
  std::vector<Eigen::Vector2d> cells;
  for (int i = goal; i >= 0; i = parent[i]) cells.push_back(g.Centre(i % W, i / W));
  std::reverse(cells.begin(), cells.end());
  // Line-of-sight shortening (greedy, farthest visible).
  std::vector<Eigen::Vector2d> path = {cells.front()};
  size_t k = 0;
  while (k + 1 < cells.size()) {
    size_t far = k + 1;
    for (size_t j = cells.size() - 1; j > k + 1; --j) {
      if (g.SegmentWalkable(cells[k], cells[j])) {
        far = j;
        break;
      }
    }
    path.push_back(cells[far]);
    k = far;
  }
  return path;
}

absl::StatusOr<std::vector<TrajectoryFrame>> GenerateTrajectory(const Scene& scene,
                                                                const WalkGrid& grid, uint64_t seed,
                                                                const TrajectoryOptions& o) {
  if (auto s = o.Validate(); !s.ok()) return s;
  const std::vector<int> main = MainComponent(grid);
  if (main.size() < 20)
    return absl::FailedPreconditionError("GenerateTrajectory: no walkable space");
  Rng rng(DeriveSeed(seed, {0x7A1, static_cast<uint64_t>(o.kind)}));
  auto random_cell = [&]() {
    const int i = main[rng.UniformInt(0, static_cast<int64_t>(main.size()) - 1)];
    // Jitter within the cell so positions are not on a lattice.
    return Eigen::Vector2d(grid.Centre(i % grid.width, i / grid.width) +
                           Eigen::Vector2d(rng.Uniform(-0.4, 0.4), rng.Uniform(-0.4, 0.4)) *
                               grid.res);
  };
  Jitter jitter(o.jitter, scene.ceiling, rng);
  std::vector<TrajectoryFrame> frames;
  frames.reserve(o.frames);
  double walked = 0;

  if (o.kind != TrajectoryKind::kTour) {
    const bool general = o.kind == TrajectoryKind::kGeneral;
    const int chunks = o.frames / 4;
    for (int c = 0; c < chunks; ++c) {
      std::vector<core::Pose2> poses;
      for (int attempt = 0; attempt < 1000 && poses.size() < 4; ++attempt) {
        poses = {core::Pose2{0, 0, rng.Uniform(-core::kPi, core::kPi)}};
        const Eigen::Vector2d p0 = random_cell();
        poses[0].x = p0.x(), poses[0].y = p0.y();
        for (int v = 1; v < 4; ++v) {
          core::Pose2 step;
          if (!general) {
            step = {rng.Uniform(0.15, 0.45), 0.0, rng.Normal() * 0.03};
          } else if (rng.Bernoulli(0.3)) {
            step = {0.0, 0.0, (rng.Bernoulli(0.5) ? 1 : -1) * rng.Uniform(0.2, 0.6)};
          } else {
            const double dir = rng.Normal() * 0.6, len = rng.Uniform(0.05, 0.4);
            step = {len * std::cos(dir), len * std::sin(dir), rng.Normal() * 0.2};
          }
          const core::Pose2 next = poses.back() * step;
          if (!grid.SegmentWalkable(poses.back().translation(), next.translation())) {
            poses.clear();
            break;
          }
          poses.push_back(next);
        }
      }
      if (poses.size() < 4)
        return absl::FailedPreconditionError("GenerateTrajectory: cannot place a chunk");
      for (int v = 0; v < 4; ++v) {
        TrajectoryFrame f;
        f.chunk = c, f.view = v, f.name = Name(c, v);
        f.camera.pose = poses[v];
        if (v > 0) walked += (poses[v].translation() - poses[v - 1].translation()).norm();
        jitter.Apply(walked, &f.camera);
        frames.push_back(f);
      }
    }
  } else {
    // Start on a cell centre: every later position lies on segments between
    // walkable cell centres checked by PlanPath.
    const Eigen::Vector2i c0 = grid.Cell(random_cell());
    Eigen::Vector2d pos = grid.Centre(c0.x(), c0.y());
    double heading = rng.Uniform(-core::kPi, core::kPi);
    double look = 0;  // look-around offset of the camera from the walking direction
    std::vector<Eigen::Vector2d> path;
    size_t next = 0;
    int failures = 0;
    while (static_cast<int>(frames.size()) < o.frames) {
      if (next >= path.size()) {
        // A new goal, preferably in another room and at least 3 m away.
        const int here = scene.building.RoomAt(pos);
        Eigen::Vector2d goal = random_cell();
        for (int k = 0; k < 20; ++k) {
          if (scene.building.RoomAt(goal) != here && (goal - pos).norm() > 3.0) break;
          goal = random_cell();
        }
        path = PlanPath(grid, pos, goal);
        next = 1;
        if (path.size() < 2) {
          if (++failures > 100)
            return absl::InternalError("GenerateTrajectory: path planning keeps failing");
          path.clear();
          continue;
        }
        path.front() = pos;
        if (frames.empty()) heading = std::atan2(path[1].y() - pos.y(), path[1].x() - pos.x());
      }
      const Eigen::Vector2d to = path[next] - pos;
      const double desired = std::atan2(to.y(), to.x());
      const double err = WrapAngle(desired - heading);
      const double turn = std::clamp(err, -o.max_turn_rad, o.max_turn_rad);
      heading = WrapAngle(heading + turn);
      // Walk (slower while turning); turn in place for sharp corners.
      double step = 0;
      if (std::abs(err) < 1.0) {
        step = std::max(0.0, o.step_m * (1 + 0.15 * rng.Normal())) * std::cos(err);
      }
      while (step > 0 && next < path.size()) {
        const Eigen::Vector2d d = path[next] - pos;
        const double len = d.norm();
        if (len <= step) {
          pos = path[next++];
          step -= len;
          walked += len;
        } else {
          pos += d / len * step;
          walked += step;
          step = 0;
        }
      }
      const double rho = 0.95;
      look = rho * look + std::sqrt(1 - rho * rho) * 0.25 * rng.Normal();
      TrajectoryFrame f;
      f.chunk = static_cast<int>(frames.size());
      f.view = -1;
      f.name = Name(f.chunk, -1);
      f.camera.pose = {pos.x(), pos.y(), WrapAngle(heading + look)};
      jitter.Apply(walked, &f.camera);
      frames.push_back(f);
    }
  }
  AddDrift(o.drift, rng, &frames);
  return frames;
}

}  // namespace floc::sim
