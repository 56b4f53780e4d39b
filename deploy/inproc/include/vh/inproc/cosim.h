#pragma once
// vh::inproc: the controller and physics cores driven by a retargeted clip in one process,
// without DDS: the glue the services' nodes do over topics (mocap targets -> controller
// targets, simulation state and contacts -> controller state), for the co-simulation
// benchmark's in-process run, the closed-loop diagnostic and the closed-loop tests.
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "vh/controller/controller.h"
#include "vh/mocap/source.h"
#include "vh/mocap/targets.h"

namespace vh::manikin {
class Model;
}
namespace vh::physics {
struct SimState;
}

namespace vh::inproc {

/// The controller's role of a mocap role; false for roles the controller has no target for.
bool ControllerRole(mocap::Role role, controller::TargetRole* out) noexcept;

/// Which controller roles are copied (all by default).
using RoleMask = std::array<bool, controller::kNumTargetRoles>;
RoleMask AllRoles() noexcept;

/// Copies the valid (confidence > 0) mocap targets of the roles in `keep` into `out`; every
/// other role of `out` becomes invalid (the controller then holds its last target).
void ToControllerTargets(const mocap::TargetSet& in, const RoleMask& keep,
                         controller::TargetSet* out) noexcept;

/// Fills step, time, q, v and each foot's contact points (the contacts between a foot's
/// links and the world) of `out` from the simulation state. q, v of `out` must be sized.
void ToRobotState(const manikin::Model& model, const physics::SimState& sim,
                  controller::RobotState* out) noexcept;

/// A clip read and retargeted as the gateway does (its config file), sampled at any time
/// with the twist from the sample one source period earlier. Throws on a bad file.
class ClipTargets {
 public:
  ClipTargets(const std::string& clip_path, const std::string& gateway_config_path);
  /// Targets at time t (clamped to the clip). Allocation-free.
  void At(double t_s, mocap::TargetSet* out) noexcept;
  double duration_s() const noexcept;

 private:
  std::unique_ptr<mocap::ClipSource> src_;
  std::unique_ptr<mocap::Retargeter> rt_;
  std::vector<mocap::SegmentPose> now_, before_;
  double h_src_ = 0.0;
};

}  // namespace vh::inproc
