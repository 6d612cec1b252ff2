// A hand-held camera's full pose in a synthetic building, and the
// conversions every writer shares.
//
// Frames and units: metres and radians. World: x right, y up (the floorplan's
// world frame), z up out of the floor (floor at z = 0); yaw CCW from +x.
// Camera: OpenCV, x right, y down, z forward (optical axis).
// The camera orientation is R_world_camera = R_world_upright(yaw) *
// Rx(pitch) * Rz(roll), where the upright camera looks horizontally along
// yaw with its y axis pointing down along gravity; positive pitch looks up,
// positive roll rotates the camera about its optical axis from x towards y
// (the image content turns counter-clockwise on screen). This factorisation
// keeps the optical axis' heading equal to yaw, as core's UprightFromCamera
// assumes.
// Thread-safety: plain value types and pure functions.
#ifndef FLOC_SIM_CAMERA_H_
#define FLOC_SIM_CAMERA_H_

#include <Eigen/Core>

#include "core/geometry.h"
#include "core/observation.h"

namespace floc::sim {

struct CameraPose {
  core::Pose2 pose;     // x, y, yaw in the world frame (yaw = optical axis heading)
  double height = 1.4;  // camera centre above the floor, metres
  double roll = 0.0;    // radians
  double pitch = 0.0;   // radians, positive looks up
};

// R_world_camera (columns: camera x, y, z axes in world coordinates).
Eigen::Matrix3d WorldFromCameraRotation(const CameraPose& camera);
// The 4x4 camera-to-world matrix (ScanNet's pose/<i>.txt convention).
Eigen::Matrix4d CameraToWorld(const CameraPose& camera);
// Recovers x, y, yaw, height, roll, pitch from a camera-to-world matrix
// (inverse of CameraToWorld for |pitch| < pi/2).
CameraPose CameraPoseFromMatrix(const Eigen::Matrix4d& camera_to_world);
// Unit gravity (pointing down) in the camera frame; (0, 1, 0) when upright.
Eigen::Vector3d GravityInCamera(const CameraPose& camera);

// The Gibson camera of F3Loc's dataset: 640x480, fx = fy = 240, cx = 320,
// cy = 240 (HFoV 106.26 degrees).
core::PinholeIntrinsics GibsonIntrinsics();

}  // namespace floc::sim

#endif  // FLOC_SIM_CAMERA_H_
