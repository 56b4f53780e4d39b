#include "vh/controller/task_space.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

namespace vh::controller {

namespace {
Eigen::Vector3d VeeSkew(const Eigen::Matrix3d& B) {
  // vee((B - B^T) / 2)
  return 0.5 * Eigen::Vector3d(B(2, 1) - B(1, 2), B(0, 2) - B(2, 0), B(1, 0) - B(0, 1));
}
double RotationAngle(const Eigen::Matrix3d& R) {
  const double c = std::clamp(0.5 * (R.trace() - 1.0), -1.0, 1.0);
  const Eigen::Vector3d s = VeeSkew(R);
  return std::atan2(s.norm(), c);
}
}  // namespace

Eigen::Vector3d SaturatedSpring(const Eigen::Matrix3d& K, const Eigen::Vector3d& e, double f_max,
                                double* energy, double* scale) noexcept {
  // Saturated in the spring's own metric s = sqrt(e^T K e): V = s^2 / 2 up to s = c, then
  // c s - c^2 / 2, so the force dV/de = min(1, c / s) K e is a gradient for any symmetric K
  // (a plain |K e| clamp is not when K is anisotropic: it pumped energy into the closed
  // loop). c = f_max / sqrt(lambda_max(K)) keeps |force| <= f_max, reached along the
  // stiffest axis; for K = k I this is exactly f_max e / |e| beyond |e| = f_max / k.
  const Eigen::Vector3d f = K * e;
  const double s2 = std::max(0.0, e.dot(f));
  if (f_max <= 0.0) {
    *energy += 0.5 * s2;
    if (scale) *scale = 1.0;
    return f;
  }
  double lmax;
  if (K.isDiagonal(0.0)) {
    lmax = K.diagonal().maxCoeff();
  } else {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
    es.computeDirect(K, Eigen::EigenvaluesOnly);
    lmax = es.eigenvalues()[2];
  }
  const double c = lmax > 0.0 ? f_max / std::sqrt(lmax) : 0.0;
  const double sn = std::sqrt(s2);
  if (sn <= c) {
    *energy += 0.5 * s2;
    if (scale) *scale = 1.0;
    return f;
  }
  const double a = c / sn;
  *energy += c * sn - 0.5 * c * c;
  if (scale) *scale = a;
  return a * f;
}

double OrientationSpring(const Eigen::Vector3d& k, const Eigen::Matrix3d& R_t,
                         const Eigen::Matrix3d& R, Eigen::Vector3d* torque) noexcept {
  Eigen::Matrix3d G = -k.asDiagonal().toDenseMatrix();
  G.diagonal().array() += 0.5 * k.sum();
  const Eigen::Matrix3d R_rel = R_t.transpose() * R;
  *torque = -2.0 * R_t * VeeSkew(R_rel * G);
  return (G * (Eigen::Matrix3d::Identity() - R_rel)).trace();
}

TaskWrench EvaluateTask(const TaskConfig& t, const FrameState& x, const FrameState& tg) noexcept {
  TaskWrench out;
  if (t.position) {
    const Eigen::Vector3d e = tg.p - x.p;
    // The target's velocity feeds the damper in the proportion the spring is not saturated
    // (1 within reach, f_max / |K e| beyond): a target out of reach that moves (an actor
    // walking away, a tall actor's fast reach) does not drag the avatar through kd v_target,
    // which max_force_N did not bound. Continuous, and the damper on -v stays whole.
    double s_ff = 1.0;
    out.wrench.head<3>() = SaturatedSpring(t.pos.kp.asDiagonal(), e, t.max_force_N, &out.energy_J, &s_ff);
    out.wrench.head<3>() += t.pos.kd.cwiseProduct(s_ff * tg.v - x.v);
    out.dissipation_W += x.v.dot(t.pos.kd.cwiseProduct(x.v));
    out.free_error = e;
    out.position_error_m = e.norm();
  }
  if (t.orientation) {
    Eigen::Vector3d tau;
    out.energy_J += OrientationSpring(t.rot.kp, tg.R, x.R, &tau);
    const Eigen::Vector3d dw_t = tg.R.transpose() * (tg.w - x.w);
    tau += tg.R * t.rot.kd.cwiseProduct(dw_t);
    out.wrench.tail<3>() = tau;
    const Eigen::Vector3d w_t = tg.R.transpose() * x.w;
    out.dissipation_W += w_t.dot(t.rot.kd.cwiseProduct(w_t));
    out.angle_error_rad = RotationAngle(tg.R.transpose() * x.R);
  }
  return out;
}

TaskWrench EvaluateGuidedTask(const TaskConfig& t, const GuideConfig& g, const FrameState& x,
                              const FrameState& tg) noexcept {
  TaskWrench out = EvaluateTask(t, x, tg);
  using P = GuideConfig::Position;
  using O = GuideConfig::Orientation;
  if (t.position && g.position != P::kNone) {
    Eigen::Matrix3d Pc;
    const Eigen::Vector3d& u = g.direction;
    switch (g.position) {
      case P::kPoint: Pc.setIdentity(); break;
      case P::kLine: Pc = Eigen::Matrix3d::Identity() - u * u.transpose(); break;
      default: Pc = u * u.transpose(); break;
    }
    const Eigen::Matrix3d Pf = Eigen::Matrix3d::Identity() - Pc;
    const Eigen::Vector3d e = tg.p - x.p;
    const Eigen::Vector3d ef = Pf * e;
    const Eigen::Vector3d ec = Pc * (g.point - x.p);
    const Eigen::Vector3d vf = Pf * x.v, vc = Pc * x.v;
    const Eigen::Matrix3d K = Pf * t.pos.kp.asDiagonal() * Pf;
    const Eigen::Matrix3d D = Pf * t.pos.kd.asDiagonal() * Pf;
    const Eigen::Vector3d f_guide = g.kp_pos * ec - g.kd_pos * vc;
    // Energy: replace the task's position potential with the guided one.
    double v_task = 0.0, v_free = 0.0;
    SaturatedSpring(t.pos.kp.asDiagonal(), e, t.max_force_N, &v_task);
    out.wrench.head<3>() = SaturatedSpring(K, ef, t.max_force_N, &v_free) + D * (tg.v - x.v) + f_guide;
    out.guide_wrench.head<3>() = f_guide;
    out.energy_J += v_free - v_task + 0.5 * g.kp_pos * ec.squaredNorm();
    out.dissipation_W += -x.v.dot(t.pos.kd.cwiseProduct(x.v)) + x.v.dot(D * x.v) +
                         g.kd_pos * vc.squaredNorm();
    (void)vf;
    out.free_error = ef;
    out.position_error_m = ec.norm();
  } else {
    out.position_error_m = 0.0;
  }
  if (t.orientation && g.orientation != O::kNone) {
    // Remove the task's orientation spring-damper; the guide replaces it.
    Eigen::Vector3d tau_task;
    out.energy_J -= OrientationSpring(t.rot.kp, tg.R, x.R, &tau_task);
    const Eigen::Vector3d w_t = tg.R.transpose() * x.w;
    out.dissipation_W -= w_t.dot(t.rot.kd.cwiseProduct(w_t));
    Eigen::Vector3d tau = Eigen::Vector3d::Zero();
    if (g.orientation == O::kFixed) {
      out.energy_J += OrientationSpring(Eigen::Vector3d::Constant(g.kp_rot), g.R_world_guide, x.R, &tau);
      out.angle_error_rad = RotationAngle(g.R_world_guide.transpose() * x.R);
    } else {
      const Eigen::Vector3d a = x.R * g.aim_axis;
      const Eigen::Vector3d r = g.point - x.p;
      const double dist = std::max(r.norm(), 1e-6);
      const Eigen::Vector3d u = r / dist;
      tau = g.kp_rot * a.cross(u);
      out.energy_J += g.kp_rot * (1.0 - a.dot(u));
      out.angle_error_rad = std::acos(std::clamp(a.dot(u), -1.0, 1.0));
      if (t.position) {
        const Eigen::Vector3d f = -g.kp_rot * (a - u * u.dot(a)) / dist;
        out.wrench.head<3>() += f;
        out.guide_wrench.head<3>() += f;
      }
    }
    tau -= g.kd_rot * x.w;
    out.dissipation_W += g.kd_rot * x.w.squaredNorm();
    out.wrench.tail<3>() = tau;
    out.guide_wrench.tail<3>() = tau;
  } else {
    out.angle_error_rad = 0.0;
  }
  return out;
}

}  // namespace vh::controller
