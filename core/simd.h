// Portable vectorisation helpers for floc's hot loops.
//
// FLOC_HOT_CLONES compiles a function twice on x86-64 GCC/Clang, for AVX2+FMA
// AVX-512 (x86-64-v4) and for the baseline, and picks one at load time (ifunc), so one binary is
// both portable and fast. Elsewhere it expands to nothing.
#ifndef FLOC_CORE_SIMD_H_
#define FLOC_CORE_SIMD_H_

#include <bit>
#include <cstdint>

// Not under ThreadSanitizer: the clones' ifunc resolvers run during
// relocation, before the TSan runtime is up, and its instrumentation of
// them crashes the process at load.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && defined(__linux__) && \
    !defined(__SANITIZE_THREAD__)
#define FLOC_HOT_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=haswell", "default")))
#else
#define FLOC_HOT_CLONES
#endif

namespace floc::core {

// exp(x) for x in [-87, 88], relative error < 1e-5, written so that the
// compiler vectorises loops calling it (no libm call, no branches), and
// exact under -fassociative-math. Values below -87 give exp(-87) (~1e-38;
// the callers only need underflow to about zero).
__attribute__((always_inline)) inline float FastExp(float x) {
  x = x < -87.0f ? -87.0f : (x > 88.0f ? 88.0f : x);
  const float t = x * 1.44269504088896341f;  // x / ln 2
  // floor(t) by truncating t + 128 > 0 (t >= -125.6 after the clamp). Not
  // the magic-number trick (t + 1.5 * 2^23 - 1.5 * 2^23): floc_core is built
  // with -fassociative-math, which folds that sum back to t, so 2^f dropped
  // out and every result was a power of two.
  const int32_t i = static_cast<int32_t>(t + 128.0f) - 128;
  const float n = static_cast<float>(i);
  const float f = t - n;  // f in [0, 1)
  // 2^f on [0, 1): least-squares polynomial, degree 6 (rel. error 6e-9).
  float p = 2.18712624e-4f;
  p = p * f + 1.23824155e-3f;
  p = p * f + 9.68618629e-3f;
  p = p * f + 5.54789125e-2f;
  p = p * f + 2.40231097e-1f;
  p = p * f + 6.93146838e-1f;
  p = p * f + 1.0f;
  const int32_t e = i + 127;
  const float scale = std::bit_cast<float>(static_cast<uint32_t>(e > 0 ? e : 0) << 23);
  return p * scale;
}

// Natural log for x > 0 (normal floats), absolute error < 1e-5, vectorisable.
// Used for entropies, where that accuracy is ample.
__attribute__((always_inline)) inline float FastLog(float x) {
  const uint32_t bits = std::bit_cast<uint32_t>(x);
  const float e = static_cast<float>(static_cast<int32_t>(bits >> 23) - 127);
  const float m = std::bit_cast<float>((bits & 0x007FFFFFu) | 0x3F800000u);  // [1, 2)
  // log2(m) on [1, 2): least-squares polynomial t * P(t), t = m - 1, degree 6.
  const float t = m - 1.0f;
  float p = -0.0260663f;
  p = p * t + 0.12191414f;
  p = p * t - 0.27736505f;
  p = p * t + 0.45689417f;
  p = p * t - 0.71789838f;
  p = p * t + 1.44251703f;
  p = p * t;
  return (e + p) * 0.69314718055994531f;
}

}  // namespace floc::core

#endif  // FLOC_CORE_SIMD_H_
