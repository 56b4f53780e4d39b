// Node config: defaults, the shipped file, and errors that name the file, line and key.
#include <gtest/gtest.h>

#include "vh/physics/config.h"

namespace vh::physics {
namespace {

std::string Error(const std::string& yaml) {
  try {
    ParseNodeConfig(yaml, "p.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no error for:\n" << yaml;
  return "";
}

TEST(Config, ShippedFileLoadsWithItsDocumentedDefaults) {
  const NodeConfig c = LoadNodeConfig(std::string(VH_SOURCE_DIR) + "/physics/config/physics.yaml");
  const WorldConfig d;
  EXPECT_EQ(c.mode, NodeConfig::Mode::kRealtime);
  EXPECT_DOUBLE_EQ(c.world.step_s, d.step_s);
  EXPECT_EQ(c.world.solver.iterations, d.solver.iterations);
  EXPECT_EQ(c.world.solver.friction_directions, d.solver.friction_directions);
  EXPECT_EQ(c.world.broadphase, d.broadphase);
  EXPECT_EQ(c.world.spherical_joints, d.spherical_joints);
  EXPECT_DOUBLE_EQ(c.posture_hold.kp_per_effort, PostureHoldConfig{}.kp_per_effort);
  EXPECT_DOUBLE_EQ(c.safe_hold.stale_after_s, SafeHoldConfig{}.stale_after_s);
  EXPECT_NE(c.scene.find("scenes/table_lean.yaml"), std::string::npos);  // resolved path
  EXPECT_EQ(c.lockstep_schedule, NodeConfig::Schedule::kSequential);
  EXPECT_EQ(c.lockstep_schedule, NodeConfig{}.lockstep_schedule);
}

TEST(Config, SphericalJointsIsABoolean) {
  EXPECT_TRUE(ParseNodeConfig("world: {spherical_joints: true}\n", "p.yaml").world.spherical_joints);
  EXPECT_FALSE(ParseNodeConfig("world: {spherical_joints: false}\n", "p.yaml").world.spherical_joints);
  const std::string e = Error("world: {spherical_joints: maybe}\n");
  EXPECT_NE(e.find("spherical_joints"), std::string::npos) << e;
}

TEST(Config, LockstepScheduleIsSequentialOrPipelined) {
  EXPECT_EQ(ParseNodeConfig("lockstep: {schedule: sequential}\n", "p.yaml").CommandDelaySteps(), 0);
  const NodeConfig c = ParseNodeConfig("lockstep: {schedule: pipelined}\n", "p.yaml");
  EXPECT_EQ(c.lockstep_schedule, NodeConfig::Schedule::kPipelined);
  EXPECT_EQ(c.CommandDelaySteps(), 1);
  std::string e = Error("lockstep:\n  schedule: parallel\n");
  EXPECT_NE(e.find("p.yaml:2"), std::string::npos) << e;
  EXPECT_NE(e.find("lockstep.schedule"), std::string::npos) << e;
  EXPECT_NE(e.find("sequential, pipelined"), std::string::npos) << e;
  // The key this replaced is refused by name, with the allowed keys listed.
  e = Error("lockstep: {command_delay_steps: 1}\n");
  EXPECT_NE(e.find("command_delay_steps"), std::string::npos) << e;
  EXPECT_NE(e.find("schedule"), std::string::npos) << e;
}

TEST(Config, ParsesValues) {
  const NodeConfig c = ParseNodeConfig(
      "mode: lockstep\nlockstep: {timeout_s: 0.5}\nworld: {step_s: 0.002, solver: {iterations: 30}}\n"
      "posture_hold: {enabled: true}\n",
      "p.yaml");
  EXPECT_EQ(c.mode, NodeConfig::Mode::kLockstep);
  EXPECT_DOUBLE_EQ(c.lockstep_timeout_s, 0.5);
  EXPECT_DOUBLE_EQ(c.world.step_s, 0.002);
  EXPECT_EQ(c.world.solver.iterations, 30);
  EXPECT_TRUE(c.posture_hold.enabled);
}

TEST(Config, ErrorsNameFileLineKeyAndRange) {
  std::string e = Error("world:\n  step_s: 0.5\n");
  EXPECT_NE(e.find("p.yaml:2"), std::string::npos) << e;
  EXPECT_NE(e.find("world.step_s"), std::string::npos) << e;
  EXPECT_NE(e.find("(0, 0.02]"), std::string::npos) << e;
  e = Error("world:\n  solver:\n    iteratons: 5\n");
  EXPECT_NE(e.find("p.yaml:3"), std::string::npos) << e;
  EXPECT_NE(e.find("iteratons"), std::string::npos) << e;
  e = Error("mode: fast\n");
  EXPECT_NE(e.find("realtime, lockstep"), std::string::npos) << e;
  e = Error("world: {broadphase: octree}\n");
  EXPECT_NE(e.find("dbvt, sap, simple"), std::string::npos) << e;
  e = Error("safe_hold: {stale_after_s: abc}\n");
  EXPECT_NE(e.find("safe_hold.stale_after_s"), std::string::npos) << e;
}

}  // namespace
}  // namespace vh::physics
