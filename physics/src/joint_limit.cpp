#include "joint_limit.h"

#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>

#include <algorithm>
#include <cmath>

namespace vh::physics {

SpeculativeJointLimit::SpeculativeJointLimit(btMultiBody* body, int link, btScalar lower,
                                             btScalar upper, btScalar erp)
    : SpeculativeLimit(body, link, 2, erp), lower_(lower), upper_(upper) {
  finalizeMultiDof();
}

void SpeculativeJointLimit::finalizeMultiDof() {
  allocateJacobiansMultiDof();  // zero-initialised
  const int offset = 6 + m_bodyA->getLink(m_linkA).m_dofOffset;
  jacobianA(0)[offset] = 1;   // row 0: q - lower >= 0
  jacobianB(1)[offset] = -1;  // row 1: upper - q >= 0
  m_numDofsFinalized = m_jacSizeBoth;
}

namespace {
int IslandOf(const btMultiBody* body, int link) {
  const btMultiBodyLinkCollider* c =
      link < 0 ? body->getBaseCollider() : body->getLink(link).m_collider;
  return c ? c->getIslandTag() : -1;
}

// Row velocity error for a limit at `distance` (> 0: not yet reached): approach at most at
// distance / dt (the impulse >= 0 only stops); at or past it, Baumgarte push-back.
btScalar LimitRhs(btScalar distance, btScalar rel_vel, btScalar erp, btScalar dt) {
  btScalar velocity_error = -rel_vel;
  btScalar positional_error = 0;
  if (distance > 0) velocity_error -= distance / dt;
  else positional_error = -distance * erp / dt;
  return positional_error + velocity_error;
}
}  // namespace

SpeculativeLimit::SpeculativeLimit(btMultiBody* body, int link, int rows, btScalar erp)
    : btMultiBodyConstraint(body, body, link, body->getLink(link).m_parent, rows, true,
                            MULTIBODY_CONSTRAINT_LIMIT),
      erp_(erp) {}

int SpeculativeLimit::getIslandIdA() const { return IslandOf(m_bodyA, m_linkA); }
int SpeculativeLimit::getIslandIdB() const { return IslandOf(m_bodyB, m_linkB); }

btMultiBodySolverConstraint& SpeculativeLimit::AddRow(btMultiBodyConstraintArray& rows,
                                                      btMultiBodyJacobianData& data,
                                                      const btContactSolverInfo& info, int row,
                                                      btScalar distance) {
  btMultiBodySolverConstraint& c = rows.expandNonInitializing();
  c.m_orgConstraint = this;
  c.m_orgDofIndex = row;
  c.m_multiBodyA = m_bodyA;
  c.m_multiBodyB = m_bodyB;
  const btVector3 zero(0, 0, 0);
  const btScalar rel_vel = fillMultiBodyConstraint(c, data, jacobianA(row), jacobianB(row), zero, zero,
                                                   zero, zero, 0, info, 0, m_maxAppliedImpulse);
  c.m_contactNormal1.setZero();
  c.m_contactNormal2.setZero();
  c.m_relpos1CrossNormal.setZero();
  c.m_relpos2CrossNormal.setZero();
  c.m_rhs = LimitRhs(distance, rel_vel, erp_, info.m_timeStep) * c.m_jacDiagABInv;
  c.m_rhsPenetration = 0;
  return c;
}

void SpeculativeJointLimit::createConstraintRows(btMultiBodyConstraintArray& rows,
                                                 btMultiBodyJacobianData& data,
                                                 const btContactSolverInfo& info) {
  if (m_numDofsFinalized != m_jacSizeBoth) finalizeMultiDof();
  const btScalar q = m_bodyA->getJointPos(m_linkA);
  const btScalar qd = m_bodyA->getJointVel(m_linkA);
  const btScalar dt = info.m_timeStep;
  setPosition(0, q - lower_);
  setPosition(1, upper_ - q);
  // Reach of this step (twice the current speed, plus a little for the acceleration).
  const btScalar reach = 2 * std::abs(qd) * dt + btScalar(0.01);
  const btMultibodyLink& link = m_bodyA->getLink(m_linkA);
  for (int row = 0; row < 2; ++row) {
    const btScalar distance = getPosition(row);  // > 0: not yet at the limit
    if (distance > reach) continue;
    btMultiBodySolverConstraint& c = AddRow(rows, data, info, row, distance);
    const btScalar direction = row ? -1 : 1;
    if (link.m_jointType == btMultibodyLink::eRevolute) {
      const btVector3 axis =
          direction * quatRotate(link.m_cachedWorldTransform.getRotation(), link.m_axes[0].m_topVec);
      c.m_relpos1CrossNormal = axis;
      c.m_relpos2CrossNormal = -axis;
    } else {
      const btVector3 axis =
          direction * quatRotate(link.m_cachedWorldTransform.getRotation(), link.m_axes[0].m_bottomVec);
      c.m_contactNormal1 = axis;
      c.m_contactNormal2 = -axis;
    }
  }
}

SpeculativeChainLimit::SpeculativeChainLimit(btMultiBody* body, int link,
                                             const spherical::ChainJoint* joint,
                                             const Eigen::Vector3d& lower,
                                             const Eigen::Vector3d& upper, btScalar erp)
    : SpeculativeLimit(body, link, 6, erp), joint_(joint), lower_(lower), upper_(upper) {
  finalizeMultiDof();
}

void SpeculativeChainLimit::finalizeMultiDof() {
  allocateJacobiansMultiDof();  // zero-initialised; the rows' entries are set every step
  m_numDofsFinalized = m_jacSizeBoth;
}

void SpeculativeChainLimit::createConstraintRows(btMultiBodyConstraintArray& rows,
                                                 btMultiBodyJacobianData& data,
                                                 const btContactSolverInfo& info) {
  if (m_numDofsFinalized != m_jacSizeBoth) finalizeMultiDof();
  Eigen::Vector3d q, qd;
  Eigen::Matrix3d rate_rows;
  joint_->FromJoint(m_bodyA->getJointPosMultiDof(m_linkA), m_bodyA->getJointVelMultiDof(m_linkA),
                    &q, &qd, &rate_rows);
  const btScalar dt = info.m_timeStep;
  const int offset = 6 + m_bodyA->getLink(m_linkA).m_dofOffset;
  for (int i = 0; i < 3; ++i) {
    const btScalar reach = 2 * std::abs(qd(i)) * dt + btScalar(0.01);
    for (int side = 0; side < 2; ++side) {
      const int row = 2 * i + side;  // side 0: q_i - lower >= 0; side 1: upper - q_i >= 0
      const btScalar distance = side ? upper_(i) - q(i) : q(i) - lower_(i);
      setPosition(row, distance);
      if (distance > reach) continue;
      // As SpeculativeJointLimit: the lower row on A, the upper row (negated) on B.
      btScalar* jac = side ? jacobianB(row) : jacobianA(row);
      for (int k = 0; k < 3; ++k) jac[offset + k] = (side ? -1 : 1) * rate_rows(i, k);
      AddRow(rows, data, info, row, distance);
    }
  }
}

}  // namespace vh::physics
