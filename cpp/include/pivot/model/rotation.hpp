#pragma once
// Rotations of the object: skew matrices, ZYX Euler angles, quaternions and the Euler-rate
// matrix W of the paper's Section III-B.
//
// Convention (stated once for the whole library): R_world_body = Rz(yaw) * Ry(pitch) * Rx(roll)
// and an Euler vector is ordered [roll, pitch, yaw], exactly like PyBullet's
// getEulerFromQuaternion / getQuaternionFromEuler. Quaternions are (x, y, z, w), also like
// PyBullet. Angular velocities handed to W are expressed in the BODY frame.

#include <Eigen/Core>

namespace pivot::model {

/// Degrees to radians as Python's math.radians computes it (deg · (π / 180)), so that a default
/// written in degrees equals, to the bit, the configuration's *_deg key converted by Python.
constexpr double deg_to_rad(double deg) noexcept { return deg * (3.141592653589793 / 180.0); }

/// [v×]: skew(v) * a == v.cross(a).
Eigen::Matrix3d skew(const Eigen::Vector3d& v) noexcept;

/// The rotation vector (axis × angle, rad, angle in [0, π]) of a rotation matrix: SO(3)'s log.
Eigen::Vector3d log_rotation(const Eigen::Matrix3d& R) noexcept;

/// R_world_body = Rz(yaw) Ry(pitch) Rx(roll) for euler = [roll, pitch, yaw] (rad).
Eigen::Matrix3d rotation_from_euler(const Eigen::Vector3d& euler) noexcept;

/// Inverse of rotation_from_euler: roll, yaw in (-pi, pi], pitch in [-pi/2, pi/2].
/// At gimbal lock (|pitch| = pi/2) roll is set to 0 and the whole rotation goes into yaw.
Eigen::Vector3d euler_from_rotation(const Eigen::Matrix3d& R) noexcept;

/// Unit quaternion (x, y, z, w) of rotation_from_euler(euler).
Eigen::Vector4d quaternion_from_euler(const Eigen::Vector3d& euler) noexcept;

/// [roll, pitch, yaw] of a quaternion (x, y, z, w); the quaternion need not be normalised.
Eigen::Vector3d euler_from_quaternion(const Eigen::Vector4d& xyzw) noexcept;

/// Rotation matrix of a quaternion (x, y, z, w); the quaternion need not be normalised.
Eigen::Matrix3d rotation_from_quaternion(const Eigen::Vector4d& xyzw) noexcept;

/// Unit quaternion (x, y, z, w) with w >= 0 of a rotation matrix.
Eigen::Vector4d quaternion_from_rotation(const Eigen::Matrix3d& R) noexcept;

/// The paper's W (Sec. III-B): Euler rates [roll_dot, pitch_dot, yaw_dot] = W * omega_body,
///   W = [[1, sφ tθ, cφ tθ], [0, cφ, -sφ], [0, sφ/cθ, cφ/cθ]],  φ = roll, θ = pitch.
/// Singular at |pitch| = pi/2 (entries become huge / infinite there; callers check).
Eigen::Matrix3d euler_rate_matrix(const Eigen::Vector3d& euler) noexcept;

/// W^-1: omega_body = W^-1 * euler_rates, = [[1, 0, -sθ], [0, cφ, sφ cθ], [0, -sφ, cφ cθ]].
/// Defined everywhere (it is W that is singular at gimbal lock).
Eigen::Matrix3d euler_rate_matrix_inverse(const Eigen::Vector3d& euler) noexcept;

}  // namespace pivot::model
