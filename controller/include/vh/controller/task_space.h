#pragma once
// Task-space spring-dampers and virtual guides as pure functions (DESIGN section 7, "Task
// correctors" and "Virtual guides"). Every spring derives from a potential, so that the
// correctors are passive (the damper only dissipates):
//   position:    V = 1/2 e^T K e, e = p_t - p (K diagonal in world axes), F = K e + D (v_t - v)
//   orientation: V = tr(G (I - R_t^T R)), G = tr(K)/2 I - K (co-stiffness; K diagonal in
//                target axes; V ~ 1/2 theta^T K theta for small angles),
//                tau = -2 R_t vee(skew(R_t^T R G)) + R_t D R_t^T (w_t - w)
// Guides (a virtual mechanism between the target and the task frame):
//   position point/line/plane through `point`: P_c projects on the constrained directions
//     (point: all, line: normal to the line, plane: along the normal), P_f = I - P_c;
//     F = P_f K P_f (p_t - p) + P_f D P_f (v_t - v) + k_c P_c (o - p) - d_c P_c v
//     (the target error acts only in the free directions; the mechanism holds the rest);
//   orientation fixed: the orientation spring goes to R_guide with k_c (target ignored);
//   orientation aim: V = k_c (1 - a . u), a = R a_task, u = (o - p)/|o - p|:
//     tau = k_c a x u - d_c w, F = -k_c (I - u u^T) a / |o - p| (the same potential's
//     force on the point, so the aim is passive too); the roll about a is left free.
// Fade: W = (1 - b) W_task + b W_guided, b = smoothstep of a linear ramp over fade_s.
// All functions are noexcept and allocation-free.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "vh/controller/config.h"

namespace vh::controller {

using Vector6d = Eigen::Matrix<double, 6, 1>;

/// A task frame or its target, world frame.
struct FrameState {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d v = Eigen::Vector3d::Zero();  ///< linear velocity of p
  Eigen::Vector3d w = Eigen::Vector3d::Zero();  ///< angular velocity
};

struct TaskWrench {
  Vector6d wrench = Vector6d::Zero();        ///< (force; torque) on the task frame, world
  Vector6d guide_wrench = Vector6d::Zero();  ///< the mechanism's (constrained) share
  double energy_J = 0.0;                     ///< potential of the springs
  double dissipation_W = 0.0;                ///< v^T D v of the dampers (>= 0)
  Eigen::Vector3d free_error = Eigen::Vector3d::Zero();  ///< P_f (p_t - p) (unguided: e)
  double position_error_m = 0.0;   ///< |p_t - p| (task) or |P_c (o - p)| (guide)
  double angle_error_rad = 0.0;    ///< angle of R_t^T R, or to R_guide / the aim line
};

/// Plain task spring-damper (no guide).
TaskWrench EvaluateTask(const TaskConfig& task, const FrameState& x, const FrameState& target) noexcept;

/// Task under a guide, fully engaged (blend 1): the guide's error quantities are reported.
TaskWrench EvaluateGuidedTask(const TaskConfig& task, const GuideConfig& guide,
                              const FrameState& x, const FrameState& target) noexcept;

/// Orientation potential tr(G (I - R_rel)) and its torque for diagonal stiffness k
/// (target axes), R_rel = R_t^T R. Returns the energy; torque in world axes.
double OrientationSpring(const Eigen::Vector3d& k, const Eigen::Matrix3d& R_t,
                         const Eigen::Matrix3d& R, Eigen::Vector3d* torque) noexcept;

/// Spring force K e saturated at f_max (0: none) in the spring's metric s = sqrt(e^T K e):
/// beyond s = f_max / sqrt(lambda_max(K)) the force is (c / s) K e, the gradient of a
/// potential linear in s, so the spring stays conservative for any symmetric K and
/// |force| <= f_max (for K = k I: f_max e / |e|). Adds its potential to *energy and, when
/// scale is given, stores the factor applied to K e (1 within, c / s beyond). RT-safe.
Eigen::Vector3d SaturatedSpring(const Eigen::Matrix3d& K, const Eigen::Vector3d& e, double f_max,
                                double* energy, double* scale = nullptr) noexcept;

/// Smoothstep 3 s^2 - 2 s^3 of s clamped to [0, 1].
inline double SmoothStep(double s) noexcept {
  s = s < 0 ? 0 : (s > 1 ? 1 : s);
  return s * s * (3.0 - 2.0 * s);
}

}  // namespace vh::controller
