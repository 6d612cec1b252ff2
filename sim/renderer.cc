#include "sim/renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/status/status.h"

namespace floc::sim {
namespace {
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kEps = 1e-4f;
}  // namespace

Renderer::Renderer(const Scene& scene, double cell_size_m) : scene_(scene) {
  cell_ = static_cast<float>(std::max(0.1, cell_size_m));
  const Rect& b = scene.building.bounds;
  gx0_ = static_cast<float>(b.x0 - 1.0);
  gy0_ = static_cast<float>(b.y0 - 1.0);
  gw_ = static_cast<int>(std::ceil((b.width() + 2.0) / cell_));
  gh_ = static_cast<int>(std::ceil((b.height() + 2.0) / cell_));
  std::vector<int32_t> counts(static_cast<size_t>(gw_) * gh_ + 1, 0);
  auto cells = [&](float x0, float y0, float x1, float y1, auto fn) {
    const int ix0 = std::clamp(static_cast<int>(std::floor((x0 - gx0_) / cell_)), 0, gw_ - 1);
    const int ix1 = std::clamp(static_cast<int>(std::floor((x1 - gx0_) / cell_)), 0, gw_ - 1);
    const int iy0 = std::clamp(static_cast<int>(std::floor((y0 - gy0_) / cell_)), 0, gh_ - 1);
    const int iy1 = std::clamp(static_cast<int>(std::floor((y1 - gy0_) / cell_)), 0, gh_ - 1);
    for (int y = iy0; y <= iy1; ++y)
      for (int x = ix0; x <= ix1; ++x) fn(static_cast<size_t>(y) * gw_ + x);
  };
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) {
      cell_start_.assign(counts.size(), 0);
      for (size_t i = 1; i < counts.size(); ++i)
        cell_start_[i] = cell_start_[i - 1] + counts[i - 1];
      refs_.assign(cell_start_.back(), 0);
      std::fill(counts.begin(), counts.end(), 0);
    }
    auto add = [&](int32_t ref) {
      return [&, ref](size_t c) {
        if (pass == 1) refs_[cell_start_[c] + counts[c]] = ref;
        ++counts[c];
      };
    };
    for (size_t i = 0; i < scene.boxes.size(); ++i) {
      const Box& bx = scene.boxes[i];
      cells(bx.lo.x(), bx.lo.y(), bx.hi.x(), bx.hi.y(), add(static_cast<int32_t>(i)));
    }
    for (size_t i = 0; i < scene.cylinders.size(); ++i) {
      const Cylinder& c = scene.cylinders[i];
      cells(c.cx - c.r, c.cy - c.r, c.cx + c.r, c.cy + c.r, add(-static_cast<int32_t>(i) - 1));
    }
  }
  gamma_lut_.resize(4097);
  for (int i = 0; i <= 4096; ++i)
    gamma_lut_[i] = static_cast<uint8_t>(std::lround(255.0 * std::pow(i / 4096.0, 1.0 / 2.2)));
}

Renderer::Hit Renderer::Trace(const Eigen::Vector3f& o, const Eigen::Vector3f& d) const {
  Hit best{kInf, 0, 2, 1};
  if (d.z() < 0) {
    best = {-o.z() / d.z(), 1, 2, 1};
  } else if (d.z() > 0) {
    best = {(scene_.ceiling - o.z()) / d.z(), 2, 2, -1};
  }
  const float fx = (o.x() - gx0_) / cell_, fy = (o.y() - gy0_) / cell_;
  int ix = static_cast<int>(std::floor(fx)), iy = static_cast<int>(std::floor(fy));
  if (ix < 0 || iy < 0 || ix >= gw_ || iy >= gh_) return best;
  const Eigen::Vector3f inv(1.0f / d.x(), 1.0f / d.y(), 1.0f / d.z());
  const int sx = d.x() > 0 ? 1 : -1, sy = d.y() > 0 ? 1 : -1;
  const float tdx = d.x() != 0 ? std::abs(cell_ * inv.x()) : kInf;
  const float tdy = d.y() != 0 ? std::abs(cell_ * inv.y()) : kInf;
  float tmx = d.x() > 0   ? ((ix + 1) * cell_ + gx0_ - o.x()) * inv.x()
              : d.x() < 0 ? (ix * cell_ + gx0_ - o.x()) * inv.x()
                          : kInf;
  float tmy = d.y() > 0   ? ((iy + 1) * cell_ + gy0_ - o.y()) * inv.y()
              : d.y() < 0 ? (iy * cell_ + gy0_ - o.y()) * inv.y()
                          : kInf;
  const int32_t num_boxes = static_cast<int32_t>(scene_.boxes.size());
  while (true) {
    const size_t c = static_cast<size_t>(iy) * gw_ + ix;
    for (int32_t k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
      const int32_t ref = refs_[k];
      if (ref >= 0) {
        const Box& b = scene_.boxes[ref];
        float t0x = (b.lo.x() - o.x()) * inv.x(), t1x = (b.hi.x() - o.x()) * inv.x();
        if (t0x > t1x) std::swap(t0x, t1x);
        float t0y = (b.lo.y() - o.y()) * inv.y(), t1y = (b.hi.y() - o.y()) * inv.y();
        if (t0y > t1y) std::swap(t0y, t1y);
        float t0z = (b.lo.z() - o.z()) * inv.z(), t1z = (b.hi.z() - o.z()) * inv.z();
        if (t0z > t1z) std::swap(t0z, t1z);
        int8_t axis = 0;
        float tn = t0x;
        if (t0y > tn) tn = t0y, axis = 1;
        if (t0z > tn) tn = t0z, axis = 2;
        const float tf = std::min(t1x, std::min(t1y, t1z));
        if (tn <= tf && tn > kEps && tn < best.t) {
          best = {tn, 3 + ref, axis, static_cast<int8_t>(d[axis] > 0 ? -1 : 1)};
        }
      } else {
        const int32_t ci = -ref - 1;
        const Cylinder& cy = scene_.cylinders[ci];
        const float ox = o.x() - cy.cx, oy = o.y() - cy.cy;
        const float a = d.x() * d.x() + d.y() * d.y();
        const float bb = ox * d.x() + oy * d.y();
        const float cc = ox * ox + oy * oy - cy.r * cy.r;
        const float disc = bb * bb - a * cc;
        if (a <= 0 || disc < 0) continue;
        const float sq = std::sqrt(disc);
        const float t0 = (-bb - sq) / a, t1 = (-bb + sq) / a;
        if (t0 > kEps && t0 < best.t) {
          const float z = o.z() + t0 * d.z();
          if (z >= cy.z0 && z <= cy.z1) {
            best = {t0, 3 + num_boxes + ci, 3, 1};
            continue;
          }
        }
        if (d.z() < 0 && o.z() > cy.z1) {  // top cap
          const float tc = (cy.z1 - o.z()) * inv.z();
          if (tc >= t0 && tc <= t1 && tc > kEps && tc < best.t)
            best = {tc, 3 + num_boxes + ci, 2, 1};
        }
      }
    }
    const float t_exit = std::min(tmx, tmy);
    if (best.t <= t_exit) break;
    if (tmx < tmy) {
      ix += sx;
      tmx += tdx;
      if (ix < 0 || ix >= gw_) break;
    } else {
      iy += sy;
      tmy += tdy;
      if (iy < 0 || iy >= gh_) break;
    }
  }
  return best;
}

Eigen::Vector3f Renderer::Shade(const Hit& h, const Eigen::Vector3f& o, const Eigen::Vector3f& d,
                                float pixel_angle) const {
  const Eigen::Vector3f p = o + h.t * d;
  Eigen::Vector3f n = Eigen::Vector3f::Zero();
  if (h.axis == 3) {
    const Cylinder& cyl = scene_.cylinders[h.id - 3 - static_cast<int32_t>(scene_.boxes.size())];
    n = Eigen::Vector3f((p.x() - cyl.cx) / cyl.r, (p.y() - cyl.cy) / cyl.r, 0.0f);
  } else {
    n[h.axis] = h.sign;
  }
  const float dist = h.t * d.norm();
  const float cosi = std::max(0.2f, std::abs(d.normalized().dot(n)));
  const Eigen::Vector3f albedo = SurfaceAlbedo(scene_, h.id, p, n, dist * pixel_angle / cosi);
  const Eigen::Vector3f q = p + 0.06f * n;
  const int li = scene_.LookupIndex(q.x(), q.y());
  Eigen::Vector3f light = scene_.ambient;
  const float f2 = scene_.light_falloff_m * scene_.light_falloff_m;
  for (int k = 0; k < 4; ++k) {
    const int l = scene_.lookup_lights[li][k];
    if (l < 0) break;
    const Light& L = scene_.lights[l];
    const Eigen::Vector3f lv = L.position - p;
    const float d2 = lv.squaredNorm();
    const float ndl = std::max(0.0f, n.dot(lv) / std::sqrt(d2 + 1e-6f));
    light += L.colour * ((0.8f * ndl + 0.2f) / (1.0f + d2 / f2));
  }
  return albedo.cwiseProduct(light);
}

absl::StatusOr<RenderedFrame> Renderer::Render(const core::PinholeIntrinsics& k,
                                               const CameraPose& camera,
                                               const RenderOptions& options,
                                               core::ThreadPool* pool) const {
  if (absl::Status s = k.Validate(); !s.ok()) return s;
  if (!camera.pose.IsFinite() || !std::isfinite(camera.height) || !std::isfinite(camera.roll) ||
      !std::isfinite(camera.pitch)) {
    return absl::InvalidArgumentError("Render: camera pose is not finite");
  }
  if (static_cast<int64_t>(k.width) * k.height > 50'000'000)
    return absl::InvalidArgumentError("Render: image larger than 50 Mpixel");
  RenderedFrame out;
  if (options.rgb) out.rgb.create(k.height, k.width, CV_8UC3);
  if (options.depth) out.depth_mm.create(k.height, k.width, CV_16UC1);
  if (options.surface_ids) out.surface_ids.create(k.height, k.width, CV_32SC1);
  const Eigen::Matrix3f R = WorldFromCameraRotation(camera).cast<float>();
  const Eigen::Vector3f o(static_cast<float>(camera.pose.x), static_cast<float>(camera.pose.y),
                          static_cast<float>(camera.height));
  std::vector<float> au(k.width);
  for (int x = 0; x < k.width; ++x) au[x] = static_cast<float>((x + 0.5 - k.cx) / k.fx);
  const float pixel_angle = static_cast<float>(1.0 / k.fx);
  const float scale = 4096.0f;
  auto rows = [&](int64_t y0, int64_t y1) {
    for (int64_t y = y0; y < y1; ++y) {
      const float bv = static_cast<float>((y + 0.5 - k.cy) / k.fy);
      const Eigen::Vector3f base = R.col(1) * bv + R.col(2);
      uint8_t* rgb = options.rgb ? out.rgb.ptr<uint8_t>(static_cast<int>(y)) : nullptr;
      uint16_t* dep = options.depth ? out.depth_mm.ptr<uint16_t>(static_cast<int>(y)) : nullptr;
      int32_t* ids =
          options.surface_ids ? out.surface_ids.ptr<int32_t>(static_cast<int>(y)) : nullptr;
      for (int x = 0; x < k.width; ++x) {
        const Eigen::Vector3f d = R.col(0) * au[x] + base;
        const Hit h = Trace(o, d);
        const bool hit = h.id != 0 && std::isfinite(h.t);
        if (dep) {
          const float mm = h.t * 1000.0f;
          dep[x] = hit && mm < 65535.5f ? static_cast<uint16_t>(std::lround(mm)) : 0;
        }
        if (ids) ids[x] = hit ? h.id : 0;
        if (rgb) {
          Eigen::Vector3f c = hit ? Shade(h, o, d, pixel_angle) : Eigen::Vector3f::Zero();
          for (int ch = 0; ch < 3; ++ch) {
            const int idx = static_cast<int>(std::clamp(c[2 - ch], 0.0f, 1.0f) * scale + 0.5f);
            rgb[3 * x + ch] = gamma_lut_[idx];
          }
        }
      }
    }
  };
  core::ParallelFor(pool, k.height, 8, rows);
  return out;
}

std::optional<RayHit> Renderer::CastPixel(const core::PinholeIntrinsics& k,
                                          const CameraPose& camera, double u, double v) const {
  const Eigen::Matrix3d R = WorldFromCameraRotation(camera);
  const Eigen::Vector3d dc((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
  const Eigen::Vector3d d = R * dc;
  const Eigen::Vector3f o(static_cast<float>(camera.pose.x), static_cast<float>(camera.pose.y),
                          static_cast<float>(camera.height));
  const Hit h = Trace(o, d.cast<float>());
  if (h.id == 0 || !std::isfinite(h.t)) return std::nullopt;
  RayHit r;
  r.depth = h.t;
  r.distance = h.t * d.norm();
  r.surface_id = h.id;
  r.point = o.cast<double>() + h.t * d;
  if (h.axis < 3) {
    r.normal[h.axis] = h.sign;
  } else {
    const Cylinder& c = scene_.cylinders[h.id - 3 - static_cast<int32_t>(scene_.boxes.size())];
    r.normal = Eigen::Vector3d(r.point.x() - c.cx, r.point.y() - c.cy, 0).normalized();
  }
  return r;
}

}  // namespace floc::sim
