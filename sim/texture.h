// Procedural, deterministic surface textures (no image files): paint, wood
// planks, tiles, noise, stripes, checker (carpet) and posters.
//
// Units: texture coordinates (u, v) are metres on the surface, except for
// posters, whose (u, v) are in [0, 1] across the poster. Colours are linear
// RGB in [0, 1]. 'footprint_m' is the size of one pixel on the surface; fine
// detail fades to its mean when it falls below a few pixels, a cheap
// substitute for mip-mapping that avoids aliasing shimmer.
// Thread-safety: pure functions of their arguments.
#ifndef FLOC_SIM_TEXTURE_H_
#define FLOC_SIM_TEXTURE_H_

#include <Eigen/Core>
#include <cstdint>

#include "sim/random.h"

namespace floc::sim {

enum class TextureKind : uint8_t { kPaint, kWood, kTiles, kNoise, kStripes, kChecker, kPoster };

struct Material {
  TextureKind kind = TextureKind::kPaint;
  Eigen::Vector3f a{0.8f, 0.8f, 0.8f};  // main colour
  Eigen::Vector3f b{0.5f, 0.5f, 0.5f};  // second colour (grout, stripes, grain)
  float scale = 0.3f;                   // feature size in metres (tile, plank, period)
  float aux = 0.0f;                     // kind-specific: grout width, stripe duty, axis
  uint32_t seed = 0;
};

// Linear RGB albedo at (u, v).
Eigen::Vector3f EvalTexture(const Material& m, float u, float v, float footprint_m);

// Random materials for the kinds of surface a building has.
Material RandomWallMaterial(Rng& rng);
Material RandomFloorMaterial(Rng& rng);
Material RandomCeilingMaterial(Rng& rng);
Material RandomFurnitureMaterial(Rng& rng);
Material RandomPosterMaterial(Rng& rng);

}  // namespace floc::sim

#endif  // FLOC_SIM_TEXTURE_H_
