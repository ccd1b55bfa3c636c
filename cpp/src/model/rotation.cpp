#include "pivot/model/rotation.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace pivot::model {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) noexcept {
  Eigen::Matrix3d s;
  s << 0.0, -v.z(), v.y(),  //
      v.z(), 0.0, -v.x(),   //
      -v.y(), v.x(), 0.0;
  return s;
}

Eigen::Vector3d log_rotation(const Eigen::Matrix3d& R) noexcept {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Eigen::Matrix3d rotation_from_euler(const Eigen::Vector3d& euler) noexcept {
  const double cr = std::cos(euler.x()), sr = std::sin(euler.x());
  const double cp = std::cos(euler.y()), sp = std::sin(euler.y());
  const double cy = std::cos(euler.z()), sy = std::sin(euler.z());
  Eigen::Matrix3d R;
  R << cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,  //
      sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,   //
      -sp, cp * sr, cp * cr;
  return R;
}

Eigen::Vector3d euler_from_rotation(const Eigen::Matrix3d& R) noexcept {
  // R(2,0) = -sin(pitch); R(2,1) = cos(pitch) sin(roll); R(2,2) = cos(pitch) cos(roll);
  // R(1,0) = sin(yaw) cos(pitch); R(0,0) = cos(yaw) cos(pitch).
  const double s_pitch = std::clamp(-R(2, 0), -1.0, 1.0);
  const double pitch = std::asin(s_pitch);
  const double c_pitch = std::hypot(R(2, 1), R(2, 2));
  if (c_pitch < 1e-12) {
    // Gimbal lock: only yaw -/+ roll is defined; put it all in yaw.
    return {0.0, pitch, std::atan2(-R(0, 1), R(1, 1))};
  }
  return {std::atan2(R(2, 1), R(2, 2)), pitch, std::atan2(R(1, 0), R(0, 0))};
}

Eigen::Vector4d quaternion_from_euler(const Eigen::Vector3d& euler) noexcept {
  const double cr = std::cos(0.5 * euler.x()), sr = std::sin(0.5 * euler.x());
  const double cp = std::cos(0.5 * euler.y()), sp = std::sin(0.5 * euler.y());
  const double cy = std::cos(0.5 * euler.z()), sy = std::sin(0.5 * euler.z());
  // q = qz(yaw) * qy(pitch) * qx(roll)
  return {sr * cp * cy - cr * sp * sy,  //
          cr * sp * cy + sr * cp * sy,  //
          cr * cp * sy - sr * sp * cy,  //
          cr * cp * cy + sr * sp * sy};
}

Eigen::Matrix3d rotation_from_quaternion(const Eigen::Vector4d& xyzw) noexcept {
  const double n2 = xyzw.squaredNorm();
  const double s = n2 > 0.0 ? 2.0 / n2 : 0.0;
  const double x = xyzw[0], y = xyzw[1], z = xyzw[2], w = xyzw[3];
  Eigen::Matrix3d R;
  R << 1.0 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y),  //
      s * (x * y + w * z), 1.0 - s * (x * x + z * z), s * (y * z - w * x),   //
      s * (x * z - w * y), s * (y * z + w * x), 1.0 - s * (x * x + y * y);
  return R;
}

Eigen::Vector3d euler_from_quaternion(const Eigen::Vector4d& xyzw) noexcept {
  return euler_from_rotation(rotation_from_quaternion(xyzw));
}

Eigen::Vector4d quaternion_from_rotation(const Eigen::Matrix3d& R) noexcept {
  // Shepperd's method: branch on the largest of the four squared components (stable).
  Eigen::Vector4d q;  // x, y, z, w
  const double trace = R.trace();
  if (trace >= R(0, 0) && trace >= R(1, 1) && trace >= R(2, 2)) {
    const double s = 2.0 * std::sqrt(1.0 + trace);
    q << (R(2, 1) - R(1, 2)) / s, (R(0, 2) - R(2, 0)) / s, (R(1, 0) - R(0, 1)) / s, 0.25 * s;
  } else if (R(0, 0) >= R(1, 1) && R(0, 0) >= R(2, 2)) {
    const double s = 2.0 * std::sqrt(1.0 + R(0, 0) - R(1, 1) - R(2, 2));
    q << 0.25 * s, (R(0, 1) + R(1, 0)) / s, (R(0, 2) + R(2, 0)) / s, (R(2, 1) - R(1, 2)) / s;
  } else if (R(1, 1) >= R(2, 2)) {
    const double s = 2.0 * std::sqrt(1.0 + R(1, 1) - R(0, 0) - R(2, 2));
    q << (R(0, 1) + R(1, 0)) / s, 0.25 * s, (R(1, 2) + R(2, 1)) / s, (R(0, 2) - R(2, 0)) / s;
  } else {
    const double s = 2.0 * std::sqrt(1.0 + R(2, 2) - R(0, 0) - R(1, 1));
    q << (R(0, 2) + R(2, 0)) / s, (R(1, 2) + R(2, 1)) / s, 0.25 * s, (R(1, 0) - R(0, 1)) / s;
  }
  if (q[3] < 0.0) q = -q;
  return q.normalized();
}

Eigen::Matrix3d euler_rate_matrix(const Eigen::Vector3d& euler) noexcept {
  const double cr = std::cos(euler.x()), sr = std::sin(euler.x());
  const double cp = std::cos(euler.y()), tp = std::tan(euler.y());
  Eigen::Matrix3d W;
  W << 1.0, sr * tp, cr * tp,  //
      0.0, cr, -sr,            //
      0.0, sr / cp, cr / cp;
  return W;
}

Eigen::Matrix3d euler_rate_matrix_inverse(const Eigen::Vector3d& euler) noexcept {
  const double cr = std::cos(euler.x()), sr = std::sin(euler.x());
  const double cp = std::cos(euler.y()), sp = std::sin(euler.y());
  Eigen::Matrix3d W_inv;
  W_inv << 1.0, 0.0, -sp,  //
      0.0, cr, sr * cp,    //
      0.0, -sr, cr * cp;
  return W_inv;
}

}  // namespace pivot::model
