#include "sim/texture.h"

#include <algorithm>
#include <cmath>

namespace floc::sim {
namespace {

inline uint32_t Hash3(int32_t x, int32_t y, uint32_t seed) {
  uint32_t h = seed * 0x9E3779B1u ^ static_cast<uint32_t>(x) * 0x85EBCA77u ^
               static_cast<uint32_t>(y) * 0xC2B2AE3Du;
  h ^= h >> 15;
  h *= 0x2C1B3C6Du;
  h ^= h >> 12;
  h *= 0x297A2D39u;
  h ^= h >> 15;
  return h;
}
inline float Hash01(int32_t x, int32_t y, uint32_t seed) {
  return static_cast<float>(Hash3(x, y, seed) >> 8) * (1.0f / 16777216.0f);
}

// Smooth value noise in [0, 1).
float ValueNoise(float x, float y, uint32_t seed) {
  const float fx = std::floor(x), fy = std::floor(y);
  const int32_t ix = static_cast<int32_t>(fx), iy = static_cast<int32_t>(fy);
  float tx = x - fx, ty = y - fy;
  tx = tx * tx * (3 - 2 * tx);
  ty = ty * ty * (3 - 2 * ty);
  const float a = Hash01(ix, iy, seed), b = Hash01(ix + 1, iy, seed);
  const float c = Hash01(ix, iy + 1, seed), d = Hash01(ix + 1, iy + 1, seed);
  return (a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty;
}

float Fractal(float x, float y, uint32_t seed) {
  return 0.6f * ValueNoise(x, y, seed) +
         0.4f * ValueNoise(2.7f * x + 5.3f, 2.7f * y + 1.7f, seed + 1);
}

// Weight of detail of size 'feature' seen with pixels of size 'footprint'.
inline float DetailWeight(float feature, float footprint) {
  return std::clamp((feature / std::max(footprint, 1e-6f) - 1.5f) / 3.0f, 0.0f, 1.0f);
}

Eigen::Vector3f Mix(const Eigen::Vector3f& a, const Eigen::Vector3f& b, float t) {
  return a + (b - a) * t;
}

Eigen::Vector3f Hsv(float h, float s, float v) {
  h = h - std::floor(h);
  const float c = v * s, x = c * (1 - std::abs(std::fmod(h * 6, 2.0f) - 1)), m = v - c;
  Eigen::Vector3f rgb;
  switch (static_cast<int>(h * 6) % 6) {
    case 0:
      rgb = {c, x, 0};
      break;
    case 1:
      rgb = {x, c, 0};
      break;
    case 2:
      rgb = {0, c, x};
      break;
    case 3:
      rgb = {0, x, c};
      break;
    case 4:
      rgb = {x, 0, c};
      break;
    default:
      rgb = {c, 0, x};
      break;
  }
  // sRGB-ish palette -> linear.
  rgb = (rgb.array() + m).matrix();
  return rgb.array().pow(2.2f).matrix();
}

Eigen::Vector3f Poster(const Material& m, float u, float v) {
  Eigen::Vector3f c = m.a;
  const float fu = u, fv = v;
  for (int k = 0; k < 5; ++k) {
    const float cx = Hash01(k, 1, m.seed), cy = Hash01(k, 2, m.seed);
    const float sz = 0.1f + 0.35f * Hash01(k, 3, m.seed);
    const bool circle = Hash01(k, 4, m.seed) < 0.5f;
    const Eigen::Vector3f col = Hsv(Hash01(k, 5, m.seed), 0.5f + 0.5f * Hash01(k, 6, m.seed),
                                    0.3f + 0.7f * Hash01(k, 7, m.seed));
    const float dx = fu - cx, dy = fv - cy;
    const bool in =
        circle ? dx * dx + dy * dy < sz * sz : std::abs(dx) < sz && std::abs(dy) < 0.6f * sz;
    if (in) c = col;
  }
  // A frame.
  if (fu < 0.03f || fu > 0.97f || fv < 0.03f || fv > 0.97f) c = m.b;
  return c;
}

}  // namespace

Eigen::Vector3f EvalTexture(const Material& m, float u, float v, float fp) {
  switch (m.kind) {
    case TextureKind::kPaint: {
      const float n = ValueNoise(u * 1.3f, v * 1.3f, m.seed) - 0.5f;
      return m.a * (1.0f + 0.08f * n);
    }
    case TextureKind::kWood: {
      const float s = m.scale;  // plank width across v
      const float pv = v / s;
      const int32_t plank = static_cast<int32_t>(std::floor(pv));
      const float len = 1.2f + 0.8f * Hash01(plank, 0, m.seed);  // plank length
      const int32_t seg = static_cast<int32_t>(std::floor((u + 3.1f * plank) / len));
      const float tone = Hash01(plank, seg, m.seed);
      const float w = DetailWeight(0.02f, fp);
      const float grain = ValueNoise(u * 1.5f, pv * 10.0f, m.seed + 7);
      Eigen::Vector3f c = Mix(m.a, m.b, 0.35f * tone + w * 0.4f * (grain - 0.5f) + 0.2f);
      const float edge = std::min(pv - std::floor(pv), 1.0f - (pv - std::floor(pv))) * s;
      if (edge < 0.003f) c = Mix(c, c * 0.5f, DetailWeight(0.01f, fp));
      return c;
    }
    case TextureKind::kTiles: {
      const float s = m.scale, g = m.aux;
      const float fu = u / s, fv = v / s;
      const int32_t tu = static_cast<int32_t>(std::floor(fu)),
                    tv = static_cast<int32_t>(std::floor(fv));
      const float ru = (fu - tu) * s, rv = (fv - tv) * s;
      const Eigen::Vector3f tile = m.a * (0.9f + 0.2f * Hash01(tu, tv, m.seed));
      const bool grout = ru < g || rv < g;
      const Eigen::Vector3f mean = Mix(tile, m.b, 2 * g / s);
      const float w = DetailWeight(std::max(g, 0.003f) * 2, fp);
      return Mix(mean, grout ? m.b : tile, w);
    }
    case TextureKind::kNoise: {
      const float n = Fractal(u / m.scale, v / m.scale, m.seed);
      return Mix(m.a, m.b, n);
    }
    case TextureKind::kStripes: {
      const float t = (m.aux > 0.5f ? v : u) / m.scale + 0.15f * ValueNoise(u, v, m.seed);
      const bool on = t - std::floor(t) < 0.5f;
      const float w = DetailWeight(m.scale * 0.5f, fp);
      return Mix(Mix(m.a, m.b, 0.5f), on ? m.a : m.b, w);
    }
    case TextureKind::kChecker: {
      const int32_t cu = static_cast<int32_t>(std::floor(u / m.scale)),
                    cv = static_cast<int32_t>(std::floor(v / m.scale));
      const float w = DetailWeight(m.scale, fp);
      const Eigen::Vector3f base = ((cu + cv) & 1) ? m.a : m.b;
      const float n = ValueNoise(u * 20.0f, v * 20.0f, m.seed) - 0.5f;
      return Mix(Mix(m.a, m.b, 0.5f), base, w) * (1.0f + 0.1f * n * DetailWeight(0.05f, fp));
    }
    case TextureKind::kPoster:
      return Poster(m, u, v);
  }
  return m.a;
}

Material RandomWallMaterial(Rng& rng) {
  Material m;
  m.seed = static_cast<uint32_t>(rng.Bits());
  const double r = rng.Uniform();
  const float h = static_cast<float>(rng.Uniform()), s = static_cast<float>(rng.Uniform(0.0, 0.35));
  m.a = Hsv(h, s, static_cast<float>(rng.Uniform(0.55, 0.95)));
  m.b = Hsv(h + 0.5f * static_cast<float>(rng.Uniform()), s,
            static_cast<float>(rng.Uniform(0.3, 0.9)));
  if (r < 0.5) {
    m.kind = TextureKind::kPaint;
  } else if (r < 0.65) {
    m.kind = TextureKind::kStripes;
    m.scale = static_cast<float>(rng.Uniform(0.05, 0.4));
    m.aux = rng.Bernoulli(0.6) ? 0.0f : 1.0f;
  } else if (r < 0.8) {
    m.kind = TextureKind::kNoise;
    m.scale = static_cast<float>(rng.Uniform(0.1, 1.0));
  } else if (r < 0.9) {
    m.kind = TextureKind::kTiles;
    m.scale = static_cast<float>(rng.Uniform(0.1, 0.4));
    m.aux = static_cast<float>(rng.Uniform(0.003, 0.01));
  } else {
    m.kind = TextureKind::kWood;
    m.a =
        Hsv(static_cast<float>(rng.Uniform(0.04, 0.11)), static_cast<float>(rng.Uniform(0.4, 0.8)),
            static_cast<float>(rng.Uniform(0.35, 0.8)));
    m.b = m.a * 0.6f;
    m.scale = static_cast<float>(rng.Uniform(0.08, 0.25));
  }
  return m;
}

Material RandomFloorMaterial(Rng& rng) {
  Material m;
  m.seed = static_cast<uint32_t>(rng.Bits());
  const double r = rng.Uniform();
  if (r < 0.4) {
    m.kind = TextureKind::kWood;
    m.a =
        Hsv(static_cast<float>(rng.Uniform(0.03, 0.12)), static_cast<float>(rng.Uniform(0.3, 0.8)),
            static_cast<float>(rng.Uniform(0.3, 0.85)));
    m.b = m.a * static_cast<float>(rng.Uniform(0.4, 0.8));
    m.scale = static_cast<float>(rng.Uniform(0.08, 0.25));
  } else if (r < 0.75) {
    m.kind = TextureKind::kTiles;
    const float h = static_cast<float>(rng.Uniform());
    m.a = Hsv(h, static_cast<float>(rng.Uniform(0.0, 0.4)),
              static_cast<float>(rng.Uniform(0.4, 0.95)));
    m.b = Hsv(h, 0.1f, static_cast<float>(rng.Uniform(0.2, 0.6)));
    m.scale = static_cast<float>(rng.Uniform(0.2, 0.8));
    m.aux = static_cast<float>(rng.Uniform(0.003, 0.012));
  } else if (r < 0.9) {
    m.kind = TextureKind::kChecker;
    const float h = static_cast<float>(rng.Uniform());
    m.a = Hsv(h, static_cast<float>(rng.Uniform(0.1, 0.6)),
              static_cast<float>(rng.Uniform(0.2, 0.7)));
    m.b = m.a * static_cast<float>(rng.Uniform(0.7, 0.95));
    m.scale = static_cast<float>(rng.Uniform(0.3, 1.0));
  } else {
    m.kind = TextureKind::kNoise;
    const float h = static_cast<float>(rng.Uniform());
    m.a = Hsv(h, static_cast<float>(rng.Uniform(0.0, 0.3)),
              static_cast<float>(rng.Uniform(0.3, 0.8)));
    m.b = m.a * 0.7f;
    m.scale = static_cast<float>(rng.Uniform(0.05, 0.5));
  }
  return m;
}

Material RandomCeilingMaterial(Rng& rng) {
  Material m;
  m.seed = static_cast<uint32_t>(rng.Bits());
  m.a = Hsv(static_cast<float>(rng.Uniform()), static_cast<float>(rng.Uniform(0.0, 0.1)),
            static_cast<float>(rng.Uniform(0.75, 0.97)));
  m.b = m.a * 0.8f;
  if (rng.Bernoulli(0.4)) {
    m.kind = TextureKind::kTiles;  // suspended ceiling panels
    m.scale = 0.6f;
    m.aux = 0.012f;
  }
  return m;
}

Material RandomFurnitureMaterial(Rng& rng) {
  Material m;
  m.seed = static_cast<uint32_t>(rng.Bits());
  const double r = rng.Uniform();
  const float h = static_cast<float>(rng.Uniform());
  m.a =
      Hsv(h, static_cast<float>(rng.Uniform(0.0, 0.9)), static_cast<float>(rng.Uniform(0.1, 0.95)));
  m.b = Hsv(h + 0.3f, static_cast<float>(rng.Uniform(0.0, 0.8)),
            static_cast<float>(rng.Uniform(0.1, 0.9)));
  if (r < 0.35) {
    m.kind = TextureKind::kWood;
    m.a = Hsv(static_cast<float>(rng.Uniform(0.03, 0.12)),
              static_cast<float>(rng.Uniform(0.3, 0.9)), static_cast<float>(rng.Uniform(0.2, 0.8)));
    m.b = m.a * 0.6f;
    m.scale = static_cast<float>(rng.Uniform(0.05, 0.2));
  } else if (r < 0.6) {
    m.kind = TextureKind::kPaint;
  } else if (r < 0.8) {
    m.kind = TextureKind::kNoise;
    m.scale = static_cast<float>(rng.Uniform(0.02, 0.3));
  } else {
    m.kind = TextureKind::kStripes;
    m.scale = static_cast<float>(rng.Uniform(0.03, 0.3));
    m.aux = rng.Bernoulli(0.5) ? 1.0f : 0.0f;
  }
  return m;
}

Material RandomPosterMaterial(Rng& rng) {
  Material m;
  m.kind = TextureKind::kPoster;
  m.seed = static_cast<uint32_t>(rng.Bits());
  m.a = Hsv(static_cast<float>(rng.Uniform()), static_cast<float>(rng.Uniform(0.0, 0.8)),
            static_cast<float>(rng.Uniform(0.3, 1.0)));
  m.b = Hsv(0, 0, static_cast<float>(rng.Uniform(0.05, 0.9)));
  return m;
}

}  // namespace floc::sim
