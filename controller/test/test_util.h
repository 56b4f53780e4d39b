#pragma once
// Shared helpers of the controller tests: a generated manikin, its feet on the floor, and
// an independent computation of the feet-held (constrained) dynamics.
#include <Eigen/Dense>
#include <random>
#include <string>

#include "vh/controller/controller.h"
#include "vh/controller/stepping.h"
#include "vh/manikin/anthropometry.h"
#include "vh/manikin/dynamics.h"
#include "vh/manikin/model.h"

namespace vh::controller::testing {

inline manikin::Model MakeManikin(double stature = 1.75, double mass = 70.0,
                                  manikin::Skeleton sk = manikin::Skeleton::kStandard) {
  manikin::AnthropometricSpec spec;
  spec.stature_m = stature;
  spec.mass_kg = mass;
  spec.skeleton = sk;
  return manikin::GenerateModel(spec);
}

/// A held pelvis task at level 1 (the scenarios' walk config: kp 300, kd 60; 60, 12).
inline TaskConfig HeldPelvisTask() {
  TaskConfig p;
  p.name = "pelvis";
  p.link = "pelvis";
  p.target = TargetRole::kPelvis;
  p.level = 1;
  p.hold = true;
  p.pos.kp.setConstant(300);
  p.pos.kd.setConstant(60);
  p.rot.kp.setConstant(60);
  p.rot.kd.setConstant(12);
  return p;
}

/// Sole corners of both feet in the world as contact points (feet flat on the floor).
inline void FeetOnFloor(const manikin::Model& model, const manikin::Data& data, RobotState* s) {
  const manikin::Role feet[2] = {manikin::Role::kLeftFoot, manikin::Role::kRightFoot};
  for (int f = 0; f < 2; ++f) {
    const auto& sole = model.Foot(feet[f]);
    s->feet[f].num_points = 4;
    for (int k = 0; k < 4; ++k) {
      s->feet[f].points_world[k] =
          data.X_world_link[sole.link] * (sole.X_link_sole * sole.corners_sole[k]);
    }
  }
}

/// Ready to step off the right foot: the neutral pose, feet on the floor, the base moving
/// toward the left foot so that the capture point is over the left sole, and the actor's
/// foot targets where the avatar's feet are.
inline void ReadyToStepOnTheLeft(const manikin::Model& model, manikin::Data& data, RobotState* s, TargetSet* t) {
  s->q = model.NeutralConfiguration();
  s->v = Eigen::VectorXd::Zero(model.nv());
  manikin::ComputeAll(model, data, s->q, s->v);
  FeetOnFloor(model, data, s);
  const double y_left = data.X_world_link[model.Foot(manikin::Role::kLeftFoot).link].translation().y();
  s->v[1] = (y_left - data.com.y()) * PendulumOmega(data.com.z());
  const manikin::Role fr[2] = {manikin::Role::kLeftFoot, manikin::Role::kRightFoot};
  const TargetRole tr[2] = {TargetRole::kLeftFoot, TargetRole::kRightFoot};
  for (int f = 0; f < 2; ++f) {
    (*t)[tr[f]].valid = true;
    (*t)[tr[f]].X_world = data.X_world_link[model.Foot(fr[f]).link];
  }
}

/// A standing pose: the neutral configuration with every joint but the legs' (hip, knee,
/// ankle, toe) perturbed uniformly in [-amp, amp] (legs straight, so the soles stay flat
/// on z = 0), at rest, FK computed, the feet's sole corners as contact points.
inline void PerturbedStandingPose(const manikin::Model& model, manikin::Data& data, unsigned seed,
                                  double amp, RobotState* s) {
  s->q = model.NeutralConfiguration();
  s->v = Eigen::VectorXd::Zero(model.nv());
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-amp, amp);
  for (int j = 0; j < model.nj(); ++j) {
    const std::string& n = model.joint_names()[j];
    bool leg = false;
    for (const char* k : {"hip", "knee", "ankle", "toe"}) leg = leg || n.find(k) != std::string::npos;
    if (!leg) s->q[7 + j] += u(rng);
  }
  manikin::ComputeAll(model, data, s->q, s->v);
  FeetOnFloor(model, data, s);
}

/// Feet-held dynamics computed directly (dense inverses): vdot = A (S^T tau - b) + c.
struct ConstrainedDynamics {
  Eigen::MatrixXd A, Jc;
  Eigen::VectorXd c;
};
inline ConstrainedDynamics FeetHeld(const manikin::Model& model, manikin::Data& data,
                                    const Eigen::VectorXd& q, const Eigen::VectorXd& v) {
  manikin::ComputeAll(model, data, q, v);
  const int nv = model.nv();
  const manikin::Role feet[2] = {manikin::Role::kLeftFoot, manikin::Role::kRightFoot};
  ConstrainedDynamics cd;
  cd.Jc.resize(12, nv);
  Eigen::VectorXd jdv(12);
  for (int f = 0; f < 2; ++f) {
    const auto& sole = model.Foot(feet[f]);
    Eigen::MatrixXd J(6, nv);
    manikin::PointJacobian(model, data, sole.link, sole.X_link_sole.translation(), J);
    cd.Jc.middleRows(6 * f, 6) = J;
    Eigen::Matrix<double, 6, 1> a;
    manikin::PointJdotV(model, data, sole.link, sole.X_link_sole.translation(), a);
    jdv.segment(6 * f, 6) = a;
  }
  const Eigen::MatrixXd Minv = data.M.inverse();
  const Eigen::MatrixXd L = (cd.Jc * Minv * cd.Jc.transpose()).inverse();
  cd.A = Minv - Minv * cd.Jc.transpose() * L * cd.Jc * Minv;
  cd.c = -Minv * cd.Jc.transpose() * L * jdv;
  return cd;
}

}  // namespace vh::controller::testing
