#include "core/track_status.h"

namespace floc::core {

const char* TrackStatusName(TrackStatus status) {
  switch (status) {
    case TrackStatus::kConverging:
      return "converging";
    case TrackStatus::kAmbiguous:
      return "ambiguous";
    case TrackStatus::kTracking:
      return "tracking";
    case TrackStatus::kLost:
      return "lost";
  }
  return "unknown";
}

void TrackStatusMachine::Reset() {
  belief_ = reported_ = TrackStatus::kConverging;
  bad_frames_ = 0;
  last_update_bad_ = false;
  has_last_pose_ = false;
}

bool TrackStatusMachine::OnUpdate(double log_evidence) {
  const bool bad = armed() && log_evidence < rules_.lost_log_evidence;
  // A jump of the MAP counts as relocalization if this update or the streak
  // just before it was bad (the floor's mass can take a few frames to win).
  last_update_bad_ = bad || bad_frames_ > 0;
  bad_frames_ = bad ? bad_frames_ + 1 : 0;
  return bad_frames_ >= rules_.lost_frames;
}

void TrackStatusMachine::MarkLost() {
  belief_ = TrackStatus::kLost;
  bad_frames_ = 0;
}

TrackStatusMachine::Decision TrackStatusMachine::Decide(const PosteriorShape& posterior) {
  Decision d;
  d.jumped = last_update_bad_ && armed() && has_last_pose_ &&
             (posterior.map_pose.translation() - last_pose_.translation()).norm() >
                 rules_.mode_separation_m;
  if (belief_ == TrackStatus::kLost || d.jumped) {
    d.status = TrackStatus::kLost;
  } else if (posterior.radius_68_m <= rules_.tracking_radius_m &&
             posterior.top_mode_mass >= rules_.tracking_mode_mass) {
    d.status = TrackStatus::kTracking;
  } else if (posterior.strong_modes >= 2) {
    d.status = TrackStatus::kAmbiguous;
  } else {
    d.status = TrackStatus::kConverging;
  }
  // After reporting kLost once, the lost rule starts afresh.
  belief_ = d.status == TrackStatus::kLost ? TrackStatus::kConverging : d.status;
  reported_ = d.status;
  has_last_pose_ = true;
  last_pose_ = posterior.map_pose;
  return d;
}

TrackStatus TrackStatusMachine::ReportFit(double fit_residual_m, double max_residual_m) {
  if (reported_ == TrackStatus::kTracking && max_residual_m > 0 &&
      fit_residual_m > max_residual_m) {
    reported_ = TrackStatus::kConverging;
  }
  return reported_;
}

}  // namespace floc::core
