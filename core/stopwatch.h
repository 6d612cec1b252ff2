// Elapsed wall time for the per-stage timings that results report
// (LocalizerTimings, MonoPrediction, MultiFramePrediction::Timings).
// Units: milliseconds, steady clock.
#ifndef FLOC_CORE_STOPWATCH_H_
#define FLOC_CORE_STOPWATCH_H_

#include <chrono>

namespace floc::core {

using StopwatchClock = std::chrono::steady_clock;

// Milliseconds from 'from' to 'to'.
inline double MsBetween(StopwatchClock::time_point from, StopwatchClock::time_point to) {
  return std::chrono::duration<double, std::milli>(to - from).count();
}

// Milliseconds since 't0'.
inline double MsSince(StopwatchClock::time_point t0) {
  return MsBetween(t0, StopwatchClock::now());
}

}  // namespace floc::core

#endif  // FLOC_CORE_STOPWATCH_H_
