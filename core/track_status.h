// The track status a localization session reports (converging, ambiguous,
// tracking, lost) and the lost-track rule, as one explicit state machine.
//
// HistogramFilter owns one and drives it; the Localizer adds its one input
// (how well the refined pose explains the frame) through the filter. The
// transitions, in the order a frame makes them:
//   OnUpdate(log_evidence)  after each measurement update: while armed, an
//                           update whose evidence is below lost_log_evidence
//                           is bad; lost_frames bad updates in a row = lost
//                           (the filter then relocalizes).
//   Reset() / MarkLost()    the belief was replaced (a reset, a relocalization)
//                           / the relocalization was caused by a lost track.
//   Decide(posterior)       once per frame, from the posterior's shape: kLost
//                           when the track was lost or the MAP jumped more than
//                           mode_separation_m after bad updates, else
//                           tracking / ambiguous / converging by concentration.
//   ReportFit(residual)     a tracking decision whose pose does not explain the
//                           frame is reported as converging.
// Two things are kept apart on purpose: the belief's own status (which arms
// the lost-track rule: it runs while the posterior is concentrated) and the
// reported status (which a poor fit may downgrade). A fit downgrade does not
// disarm the rule, so a camera kidnapped while its fit is poor is still seen.
// Units: metres; map frame for poses.
// Thread-safety: not thread-safe; one filter, one machine.
#ifndef FLOC_CORE_TRACK_STATUS_H_
#define FLOC_CORE_TRACK_STATUS_H_

#include "core/geometry.h"

namespace floc::core {

enum class TrackStatus { kConverging, kAmbiguous, kTracking, kLost };
const char* TrackStatusName(TrackStatus status);

struct TrackStatusRules {
  double tracking_radius_m = 0.5;    // r68 at most this ...
  double tracking_mode_mass = 0.8;   // ... and the top mode holding this much -> tracking
  double ambiguous_mode_mass = 0.1;  // modes with this much count as strong; 2+ -> ambiguous
  double mode_separation_m = 1.0;    // a MAP move beyond this after bad updates is a jump
  double lost_log_evidence = -6.0;   // an armed update below this is bad
  int lost_frames = 5;               // bad updates in a row that lose the track
};

// What Decide needs of a posterior.
struct PosteriorShape {
  Pose2 map_pose;            // the reported (MAP) pose
  double radius_68_m = 0;    // 68 % of the mass within this radius of it
  double top_mode_mass = 0;  // mass of the MAP's mode
  int strong_modes = 0;      // modes with at least ambiguous_mode_mass
};

class TrackStatusMachine {
 public:
  explicit TrackStatusMachine(const TrackStatusRules& rules) : rules_(rules) {}

  void Reset();
  // Returns true when this update lost the track.
  bool OnUpdate(double log_evidence);
  void MarkLost();

  struct Decision {
    TrackStatus status = TrackStatus::kConverging;
    bool jumped = false;  // the MAP jumped after bad updates (reported as lost)
  };
  Decision Decide(const PosteriorShape& posterior);
  // A kTracking report becomes kConverging when fit_residual_m exceeds
  // max_residual_m (> 0; 0 disables). Returns the reported status.
  TrackStatus ReportFit(double fit_residual_m, double max_residual_m);

  TrackStatus status() const { return reported_; }  // as last reported
  // The lost-track rule runs: the last decision found the belief tracking.
  bool armed() const { return belief_ == TrackStatus::kTracking; }
  // Inside or right after a run of bad updates (the filter holds its window).
  bool in_bad_streak() const { return bad_frames_ > 0 || last_update_bad_; }

 private:
  const TrackStatusRules rules_;
  TrackStatus belief_ = TrackStatus::kConverging;    // arms the lost rule
  TrackStatus reported_ = TrackStatus::kConverging;  // what the session says
  int bad_frames_ = 0;
  bool last_update_bad_ = false;
  bool has_last_pose_ = false;
  Pose2 last_pose_;
};

}  // namespace floc::core

#endif  // FLOC_CORE_TRACK_STATUS_H_
