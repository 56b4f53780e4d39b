#pragma once
// The simulated world: the manikin as a Bullet Featherstone multibody (double precision)
// with a floating base, joint limits, friction and self-collision, plus the scene's floor,
// rigid bodies and tools. No Bullet header here: Bullet lives in physics/src only.
//
// Conventions are the manikin's (manikin/model.h): q = [p_world_base (3), quat
// world_base (x, y, z, w) (4), joint angles (nj)], v = [base origin linear velocity (world,
// 3), base angular velocity (world, 3), joint rates (nj)], joints in the model's order.
//
// Body ids (contacts, objects), as in idl/vh.idl: 0..num_links-1 = manikin link index;
// kObjectIdBase + i = object i of state().objects (the floor first when enabled, then the
// scene's bodies in file order, then the tools); -1 unknown.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vh/physics/config.h"
#include "vh/physics/scene.h"

namespace vh::manikin {
class Model;
}

namespace vh::physics {

inline constexpr int kObjectIdBase = 1000;
inline constexpr int kMaxContacts = 32;  // = vh::kMaxContacts of the IDL

/// One contact point. Forces are those the solver applied during the last step, on body
/// a, world frame [N]. normal points from b towards a.
struct Contact {
  int body_a = -1;
  int body_b = -1;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();    // world, on body b
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // world, b -> a
  double normal_force_N = 0.0;                        // >= 0
  Eigen::Vector3d friction_force_N = Eigen::Vector3d::Zero();  // world, on a
  double penetration_m = 0.0;                         // >= 0 when overlapping
};

/// A floor / scene body / tool, every step.
struct ObjectState {
  std::string name;        // set at Create (never changes: no allocation in Step)
  int id = -1;             // kObjectIdBase + index
  bool dynamic = false;    // false: static (floor, table, wall)
  bool tool = false;       // held by a manikin link
  Eigen::Isometry3d X_world_object = Eigen::Isometry3d::Identity();
  Eigen::Vector3d linear_velocity = Eigen::Vector3d::Zero();   // world, of the origin
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();  // world
  // Sum of all contact forces on this object during the last step (every contact, also
  // those beyond kMaxContacts), world [N].
  Eigen::Vector3d contact_force_N = Eigen::Vector3d::Zero();
};

struct SimState {
  uint64_t step = 0;                 // number of steps taken since Reset
  double time_s = 0.0;               // step * step_s
  Eigen::VectorXd q;                 // nq
  Eigen::VectorXd v;                 // nv
  Eigen::VectorXd tau_applied;       // nj: torques applied in the last step (after limits)
  Eigen::Vector3d com = Eigen::Vector3d::Zero();  // whole-body CoM (manikin links), world
  std::array<Contact, kMaxContacts> contacts;
  int num_contacts = 0;
  int contacts_dropped = 0;          // contact points beyond kMaxContacts in the last step
  std::vector<ObjectState> objects;  // sized at Create
  // Sum of contact forces on each manikin link during the last step, world [N] (num_links).
  std::vector<Eigen::Vector3d> link_contact_force_N;
};

enum class StepStatus {
  kOk,
  kRejectedTorque,  // tau had the wrong size or a NaN/Inf: zero torque was applied
  kDiverged,        // the state became non-finite; call Reset
};

/// Counters since Create.
struct WorldCounters {
  uint64_t steps = 0;
  uint64_t rejected_torques = 0;
  uint64_t clamped_torques = 0;      // steps in which at least one torque hit its limit
  uint64_t contacts_dropped = 0;
  uint64_t diverged = 0;
};

class World {
 public:
  /// Builds the world. Throws std::invalid_argument on a bad config and SceneError (with
  /// the tool's line) when a tool names an unknown link. The model must outlive the world.
  /// Manikin links keep the model's masses, COMs and inertias exactly; every link gets a
  /// collider (an inert one when the model gives none, TRAPS); torques are limited to the
  /// model's effort limits.
  static std::unique_ptr<World> Create(const manikin::Model& model, const Scene& scene,
                                       const WorldConfig& config);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  /// Sets the manikin state (sizes nq, nv; quaternion normalised here), puts every scene
  /// object back to its initial pose and velocity, clears external forces, contact caches
  /// and the step counter. Throws std::invalid_argument on wrong sizes / non-finite values.
  void Reset(const Eigen::Ref<const Eigen::VectorXd>& q,
             const Eigen::Ref<const Eigen::VectorXd>& v);

  /// Advances one step of config().step_s with joint torques tau_joint (nj) [N*m or N],
  /// clamped to the model's effort limits. RT-safe: no allocation, no lock, never throws.
  /// Deterministic: the same Reset and torque sequence gives bit-identical states.
  StepStatus Step(const Eigen::Ref<const Eigen::VectorXd>& tau_joint) noexcept;

  /// State after the last Step/Reset.
  const SimState& state() const noexcept;
  const WorldCounters& counters() const noexcept;
  const manikin::Model& model() const noexcept;
  const WorldConfig& config() const noexcept;

  /// Index into state().objects of a named object, or -1.
  int ObjectIndex(const std::string& name) const;

  /// External force on a manikin link (link index) or object (kObjectIdBase + index),
  /// applied at a world point during every following step until cleared [N, world].
  /// Not RT-critical, but allocation-free. Returns false for an unknown body.
  bool SetExternalForce(int body, const Eigen::Vector3d& force_world,
                        const Eigen::Vector3d& point_world) noexcept;
  void ClearExternalForces() noexcept;

  /// Links whose 3-revolute chain is one spherical Bullet link (WorldConfig::
  /// spherical_joints; empty when off), in link order.
  const std::vector<std::string>& spherical_links() const noexcept;

  /// World pose of a manikin link's frame as simulated (for tests and tools).
  Eigen::Isometry3d LinkPose(int link) const noexcept;

  struct Impl;

 private:
  explicit World(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace vh::physics
