#pragma once
// A chain of three revolute joints with mutually orthogonal axes through one point (the
// manikin's hips, spine, neck: flexion, then lateral bending / abduction, then axial
// rotation) seen as one spherical joint, and the maps between the chain's three angles
// (the model's coordinates, what the controller reads and commands) and the spherical
// joint's rotation, angular velocity and generalized force (what Bullet integrates).
//
// Frames: J = the chain's joint frame (the first revolute's joint frame; the second and
// third joint frames coincide with it at zero angles), C = the chain's last link frame
// (the segment that carries mass and colliders). R(q) = R_J_C = Rot(a1, q1) Rot(a2, q2)
// Rot(a3, q3), axes a1, a2, a3 unit vectors in J (= in C at zero).
//
// Maps (omega_C = angular velocity of C relative to the chain's parent, in C):
//   omega_C = E(q) qdot,   E = [Rot(a3,-q3) Rot(a2,-q2) a1,  Rot(a3,-q3) a2,  a3]
//   generalized forces of equal power (tau_rev . qdot = tau_s . omega_C for every qdot):
//   tau_rev = E^T tau_s, so tau_s = E^-T tau_rev
//   each angle's rate as a row on omega: dq_i/dt = (E^-1)_i omega_C
// det E = +-cos(q2): the chain is singular at |q2| = pi/2 (gimbal lock). World only builds
// a spherical link when the chain's limits keep |q2| <= kMaxMiddleAngle; beyond that the
// maps below clamp q2 to +-kMaxInvertAngle (bounded, never NaN; unreachable under limits).
//
// Pure Eigen, fixed size: real-time safe (no allocation), never throws.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vh::physics::spherical {

/// Largest |q2| limit a chain may have to become a spherical link [rad] (70 deg: E's
/// condition number stays <= 1/cos(70 deg) ~ 2.9).
inline constexpr double kMaxMiddleAngle = 70.0 * M_PI / 180.0;
/// Largest |q1|, |q3| limit [rad]: the angles are read back with atan2 in (-pi, pi].
inline constexpr double kMaxOuterAngle = M_PI - 0.3;
/// q2 is clamped to this in E^-1 (only reachable when limits are off or violated).
inline constexpr double kMaxInvertAngle = 0.5 * M_PI - 0.05;

struct ChainAxes {
  Eigen::Matrix3d B = Eigen::Matrix3d::Identity();  ///< columns a1, a2, a3 (in J)
  double lambda = 1.0;                              ///< det B = +-1 (handedness)
};

/// Axes of a chain; false (and *out unchanged) unless they are unit and mutually
/// orthogonal within 1e-9.
bool MakeChainAxes(const Eigen::Vector3d& a1, const Eigen::Vector3d& a2, const Eigen::Vector3d& a3,
                   ChainAxes* out) noexcept;

/// R_J_C(q) = Rot(a1, q1) Rot(a2, q2) Rot(a3, q3).
Eigen::Matrix3d ChainRotation(const ChainAxes& ax, const Eigen::Vector3d& q) noexcept;

/// The angles q with ChainRotation(q) = R and |q2| <= pi/2, q1, q3 in (-pi, pi] (unique
/// for |q2| < pi/2). R must be a rotation.
Eigen::Vector3d ChainAngles(const ChainAxes& ax, const Eigen::Matrix3d& R) noexcept;

/// E(q): omega_C = E(q) qdot (angular velocity of C relative to J's body, in C).
Eigen::Matrix3d RateMatrix(const ChainAxes& ax, const Eigen::Vector3d& q) noexcept;

/// E(q)^-1 with q2 clamped to +-kMaxInvertAngle.
Eigen::Matrix3d InverseRateMatrix(const ChainAxes& ax, const Eigen::Vector3d& q) noexcept;

/// The chain as Bullet's spherical joint of the link C, whose Bullet frame b (C's CoM on its
/// principal axes) has axes R_C_b in C. Bullet's joint position is the quaternion
/// (x, y, z, w) of R_b0_b (b relative to its zero-angle pose, in b0) and its dof velocity
/// and generalized force are expressed in b (verified in world_test: the child's rotation
/// over a step, and the spherical world against the revolute one):
///   R_b0_b = R_C_b^T R(q) R_C_b,   omega_b = R_C_b^T E(q) qdot,
///   tau_b = R_C_b^T E^-T tau_rev,  dq/dt = E^-1 R_C_b omega_b.
struct ChainJoint {
  ChainAxes axes;
  Eigen::Matrix3d R_C_b = Eigen::Matrix3d::Identity();

  /// Chain angles and rates from Bullet's joint state; *rate_rows = E^-1 R_C_b (row i:
  /// dq_i/dt as a function of omega_b). Any pointer may be null.
  void FromJoint(const double* quat_xyzw, const double* omega_b, Eigen::Vector3d* q,
                 Eigen::Vector3d* qdot, Eigen::Matrix3d* rate_rows) const noexcept;
  /// Bullet's joint state from the chain angles and rates.
  void ToJoint(const Eigen::Vector3d& q, const Eigen::Vector3d& qdot, double* quat_xyzw,
               double* omega_b) const noexcept;
};

}  // namespace vh::physics::spherical
