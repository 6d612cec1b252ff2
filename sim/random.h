// Deterministic random numbers for the simulator.
//
// std:: distributions are implementation-defined (libstdc++ and libc++ give
// different sequences for the same engine), so every distribution here is
// computed from the raw 64-bit output of std::mt19937_64, whose sequence the
// C++ standard fixes. The same seed therefore gives the same buildings,
// trajectories and images with any standard library.
// Thread-safety: an Rng is not thread-safe; give each thread its own (derive
// seeds with DeriveSeed).
#ifndef FLOC_SIM_RANDOM_H_
#define FLOC_SIM_RANDOM_H_

#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <random>

namespace floc::sim {

// SplitMix64 finaliser: a bijective 64-bit mix.
inline uint64_t Mix64(uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// A seed for a sub-stream, e.g. DeriveSeed(seed, {building, sequence, kTag}).
inline uint64_t DeriveSeed(uint64_t seed, std::initializer_list<uint64_t> path) {
  uint64_t h = Mix64(seed ^ 0x6A09E667F3BCC909ull);
  for (uint64_t p : path) h = Mix64(h ^ Mix64(p + 0x3C6EF372FE94F82Bull));
  return h;
}

class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}

  uint64_t Bits() { return engine_(); }
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [lo, hi] (inclusive); REQUIRES lo <= hi.
  int64_t UniformInt(int64_t lo, int64_t hi) {
    const uint64_t span = static_cast<uint64_t>(hi - lo) + 1;
    if (span == 0) return static_cast<int64_t>(engine_());
    // Rejection sampling for exact uniformity.
    const uint64_t limit = UINT64_MAX - UINT64_MAX % span;
    uint64_t r;
    do {
      r = engine_();
    } while (r >= limit);
    return lo + static_cast<int64_t>(r % span);
  }
  bool Bernoulli(double p) { return Uniform() < p; }
  // Standard normal by Box-Muller (no cached second value, so the stream
  // position depends only on the number of calls).
  double Normal() {
    double u1 = Uniform();
    while (u1 <= 0.0) u1 = Uniform();
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  double Normal(double mean, double sigma) { return mean + sigma * Normal(); }
  // Index drawn with probability proportional to 'weights' (all >= 0, sum > 0).
  template <typename Container>
  size_t Choose(const Container& weights) {
    double total = 0;
    for (double w : weights) total += w;
    double r = Uniform() * total;
    size_t i = 0;
    for (double w : weights) {
      if (r < w) return i;
      r -= w;
      ++i;
    }
    return i == 0 ? 0 : i - 1;
  }

 private:
  std::mt19937_64 engine_;
};

}  // namespace floc::sim

#endif  // FLOC_SIM_RANDOM_H_
