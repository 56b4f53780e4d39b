#include "spherical_chain.h"

#include <algorithm>
#include <cmath>

namespace vh::physics::spherical {

bool MakeChainAxes(const Eigen::Vector3d& a1, const Eigen::Vector3d& a2, const Eigen::Vector3d& a3,
                   ChainAxes* out) noexcept {
  constexpr double kTol = 1e-9;
  for (const Eigen::Vector3d* a : {&a1, &a2, &a3})
    if (std::abs(a->norm() - 1.0) > kTol) return false;
  if (std::abs(a1.dot(a2)) > kTol || std::abs(a2.dot(a3)) > kTol || std::abs(a1.dot(a3)) > kTol)
    return false;
  out->B.col(0) = a1;
  out->B.col(1) = a2;
  out->B.col(2) = a3;
  out->lambda = out->B.determinant() > 0 ? 1.0 : -1.0;
  return true;
}

Eigen::Matrix3d ChainRotation(const ChainAxes& ax, const Eigen::Vector3d& q) noexcept {
  return (Eigen::AngleAxisd(q(0), ax.B.col(0)) * Eigen::AngleAxisd(q(1), ax.B.col(1)) *
          Eigen::AngleAxisd(q(2), ax.B.col(2)))
      .toRotationMatrix();
}

// With B = [a1 a2 a3] orthogonal of determinant lambda, B Rot(e_i, t) B^T = Rot(a_i, lambda t)
// (conjugation by a reflection reverses the angle), so M = B^T R B = Rx(a) Ry(b) Rz(c) with
// (a, b, c) = lambda q, whose entries give M02 = sin b, M12 = -sin a cos b, M22 = cos a cos b,
// M01 = -cos b sin c, M00 = cos b cos c.
Eigen::Vector3d ChainAngles(const ChainAxes& ax, const Eigen::Matrix3d& R) noexcept {
  const Eigen::Matrix3d M = ax.B.transpose() * R * ax.B;
  const double b = std::asin(std::clamp(M(0, 2), -1.0, 1.0));
  const double a = std::atan2(-M(1, 2), M(2, 2));
  const double c = std::atan2(-M(0, 1), M(0, 0));
  return ax.lambda * Eigen::Vector3d(a, b, c);
}

Eigen::Matrix3d RateMatrix(const ChainAxes& ax, const Eigen::Vector3d& q) noexcept {
  const Eigen::Matrix3d R3t = Eigen::AngleAxisd(-q(2), ax.B.col(2)).toRotationMatrix();
  const Eigen::Matrix3d R2t = Eigen::AngleAxisd(-q(1), ax.B.col(1)).toRotationMatrix();
  Eigen::Matrix3d E;
  E.col(0) = R3t * (R2t * ax.B.col(0));
  E.col(1) = R3t * ax.B.col(1);
  E.col(2) = ax.B.col(2);
  return E;
}

Eigen::Matrix3d InverseRateMatrix(const ChainAxes& ax, const Eigen::Vector3d& q) noexcept {
  const Eigen::Vector3d qc(q(0), std::clamp(q(1), -kMaxInvertAngle, kMaxInvertAngle), q(2));
  return RateMatrix(ax, qc).inverse();
}

void ChainJoint::FromJoint(const double* quat_xyzw, const double* omega_b, Eigen::Vector3d* q,
                           Eigen::Vector3d* qdot, Eigen::Matrix3d* rate_rows) const noexcept {
  const Eigen::Quaterniond qb(quat_xyzw[3], quat_xyzw[0], quat_xyzw[1], quat_xyzw[2]);
  const Eigen::Matrix3d R = R_C_b * qb.normalized().toRotationMatrix() * R_C_b.transpose();
  const Eigen::Vector3d angles = ChainAngles(axes, R);
  const Eigen::Matrix3d rows = InverseRateMatrix(axes, angles) * R_C_b;
  if (q) *q = angles;
  if (qdot) *qdot = rows * Eigen::Vector3d(omega_b[0], omega_b[1], omega_b[2]);
  if (rate_rows) *rate_rows = rows;
}

void ChainJoint::ToJoint(const Eigen::Vector3d& q, const Eigen::Vector3d& qdot, double* quat_xyzw,
                         double* omega_b) const noexcept {
  const Eigen::Quaterniond qb(R_C_b.transpose() * ChainRotation(axes, q) * R_C_b);
  quat_xyzw[0] = qb.x();
  quat_xyzw[1] = qb.y();
  quat_xyzw[2] = qb.z();
  quat_xyzw[3] = qb.w();
  const Eigen::Vector3d w = R_C_b.transpose() * (RateMatrix(axes, q) * qdot);
  for (int k = 0; k < 3; ++k) omega_b[k] = w(k);
}

}  // namespace vh::physics::spherical
