#include "server/frame.h"

namespace floc::server {

const char* ObservationKindName(ObservationKind kind) {
  switch (kind) {
    case ObservationKind::kDepth:
      return "depth";
    case ObservationKind::kRays:
      return "rays";
    case ObservationKind::kRgb:
      return "rgb";
  }
  return "unknown";
}

ObservationKind KindOf(const FrameObservation& observation) {
  struct Kind {
    ObservationKind operator()(const DepthPng16&) const { return ObservationKind::kDepth; }
    ObservationKind operator()(const DepthRawFloat32&) const { return ObservationKind::kDepth; }
    ObservationKind operator()(const RgbImage&) const { return ObservationKind::kRgb; }
    ObservationKind operator()(const core::Rays&) const { return ObservationKind::kRays; }
  };
  return std::visit(Kind{}, observation);
}

}  // namespace floc::server
