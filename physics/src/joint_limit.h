#pragma once
// A revolute/prismatic joint limit for btMultiBody that also acts BEFORE the limit is
// reached (speculative), like Bullet's contacts. Bullet 3.24's btMultiBodyJointLimitConstraint
// only creates its rows once a limit is already violated, so a joint overshoots by
// |qdot| * dt before it is pushed back (0.1 rad at 100 rad/s and 1 ms, measured). Here a
// row exists whenever the joint could reach its limit within the step; while the limit is
// not reached it only forbids approaching faster than (distance / dt), so it never pulls.
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraint.h>

#include "spherical_chain.h"

namespace vh::physics {

/// What both limits share: a constraint of a link on its parent (same body), the islands
/// of their colliders, and one speculative row at `distance` (> 0: not yet reached) over
/// the row's Jacobians as set: approach at most at distance / dt, Baumgarte push-back past
/// it (erp: fraction of a violation removed per step).
class SpeculativeLimit : public btMultiBodyConstraint {
 public:
  int getIslandIdA() const override;
  int getIslandIdB() const override;
  void debugDraw(btIDebugDraw*) override {}

 protected:
  SpeculativeLimit(btMultiBody* body, int link, int rows, btScalar erp);
  /// Appends row `row` to `rows`, its contact normals and cross normals zero.
  btMultiBodySolverConstraint& AddRow(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                                      const btContactSolverInfo& info, int row, btScalar distance);
  btScalar erp_;
};

class SpeculativeJointLimit : public SpeculativeLimit {
 public:
  /// erp: fraction of a violation removed per step.
  SpeculativeJointLimit(btMultiBody* body, int link, btScalar lower, btScalar upper, btScalar erp);

  void finalizeMultiDof() override;
  void createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                            const btContactSolverInfo& info) override;

 private:
  btScalar lower_, upper_;
};

/// The same limits for the three angles of a chain built as one spherical link (see
/// spherical_chain.h): angle i's rows act on the link's three dofs with the row
/// dq_i/domega_b = (E^-1 R_C_b)_i, recomputed from the joint's quaternion every step, with
/// the same speculative reach and push-back as above. Up to 6 rows (2 per angle).
class SpeculativeChainLimit : public SpeculativeLimit {
 public:
  /// joint must outlive the constraint. lower/upper: the chain's angle limits [rad].
  SpeculativeChainLimit(btMultiBody* body, int link, const spherical::ChainJoint* joint,
                        const Eigen::Vector3d& lower, const Eigen::Vector3d& upper, btScalar erp);

  void finalizeMultiDof() override;
  void createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                            const btContactSolverInfo& info) override;

 private:
  const spherical::ChainJoint* joint_;
  Eigen::Vector3d lower_, upper_;
};

}  // namespace vh::physics
