#include "sim/camera.h"

#include <Eigen/Geometry>
#include <cmath>

namespace floc::sim {

Eigen::Matrix3d WorldFromCameraRotation(const CameraPose& camera) {
  const double c = std::cos(camera.pose.yaw), s = std::sin(camera.pose.yaw);
  Eigen::Matrix3d world_from_upright;
  // Columns: upright x (right) = heading rotated -90 deg, y (down), z (forward).
  world_from_upright << s, 0, c,  //
      -c, 0, s,                   //
      0, -1, 0;
  const Eigen::Matrix3d rx = Eigen::AngleAxisd(camera.pitch, Eigen::Vector3d::UnitX()).matrix();
  const Eigen::Matrix3d rz = Eigen::AngleAxisd(camera.roll, Eigen::Vector3d::UnitZ()).matrix();
  return world_from_upright * rx * rz;
}

Eigen::Matrix4d CameraToWorld(const CameraPose& camera) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = WorldFromCameraRotation(camera);
  m(0, 3) = camera.pose.x;
  m(1, 3) = camera.pose.y;
  m(2, 3) = camera.height;
  return m;
}

CameraPose CameraPoseFromMatrix(const Eigen::Matrix4d& camera_to_world) {
  CameraPose out;
  const Eigen::Matrix3d r = camera_to_world.topLeftCorner<3, 3>();
  const Eigen::Vector3d z = r.col(2);  // optical axis in the world
  out.pose.x = camera_to_world(0, 3);
  out.pose.y = camera_to_world(1, 3);
  out.height = camera_to_world(2, 3);
  out.pose.yaw = std::atan2(z.y(), z.x());
  CameraPose upright = out;
  upright.roll = upright.pitch = 0;
  // R_upright_camera = Rx(pitch) Rz(roll).
  const Eigen::Matrix3d m = WorldFromCameraRotation(upright).transpose() * r;
  // Rx(p) Rz(r) = [[cr, -sr, 0], [cp sr, cp cr, -sp], [sp sr, sp cr, cp]].
  out.pitch = std::atan2(-m(1, 2), m(2, 2));
  out.roll = std::atan2(-m(0, 1), m(0, 0));
  return out;
}

Eigen::Vector3d GravityInCamera(const CameraPose& camera) {
  return WorldFromCameraRotation(camera).transpose() * Eigen::Vector3d(0, 0, -1);
}

core::PinholeIntrinsics GibsonIntrinsics() {
  core::PinholeIntrinsics k;
  k.fx = k.fy = 240.0;
  k.cx = 320.0;
  k.cy = 240.0;
  k.width = 640;
  k.height = 480;
  return k;
}

}  // namespace floc::sim
