// YAML config of the physics node and the validation of every value.
#include "vh/physics/config.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace vh::physics {
namespace {

void Range(const std::string& src, const std::string& key, double v, double lo, double hi,
           bool lo_open = false) {
  if (!std::isfinite(v) || v < lo || v > hi || (lo_open && v == lo)) {
    std::ostringstream s;
    s << src << ": '" << key << "' = " << v << " out of range " << (lo_open ? "(" : "[") << lo
      << ", " << hi << "]";
    throw ConfigError(s.str());
  }
}

struct Reader {
  std::string src;
  std::string Where(const YAML::Node& n, const std::string& key) const {
    return src + ":" + std::to_string(n.Mark().line + 1) + ": '" + key + "'";
  }
  void Keys(const YAML::Node& n, const std::string& section, const std::set<std::string>& ok) const {
    if (!n.IsMap()) throw ConfigError(src + ":" + std::to_string(n.Mark().line + 1) + ": '" +
                                      section + "' must be a map");
    for (auto it = n.begin(); it != n.end(); ++it) {
      const auto k = it->first.as<std::string>();
      if (!ok.count(k)) {
        std::string list;
        for (const auto& a : ok) list += (list.empty() ? "" : ", ") + a;
        throw ConfigError(Where(it->first, section.empty() ? k : section + "." + k) +
                          ": unknown key (allowed: " + list + ")");
      }
    }
  }
  template <class T>
  void Get(const YAML::Node& n, const std::string& key, T* out, const std::string& section,
           double lo, double hi, bool lo_open = false) const {
    const YAML::Node v = n[key];
    if (!v) return;
    const std::string name = section.empty() ? key : section + "." + key;
    try {
      *out = v.as<T>();
    } catch (const YAML::Exception&) {
      throw ConfigError(Where(v, name) + ": wrong type");
    }
    if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
      const double d = static_cast<double>(*out);
      if (!std::isfinite(d) || d < lo || d > hi || (lo_open && d == lo)) {
        std::ostringstream s;
        s << Where(v, name) << " = " << d << " out of range " << (lo_open ? "(" : "[") << lo
          << ", " << hi << "]";
        throw ConfigError(s.str());
      }
    }
  }
  void Str(const YAML::Node& n, const std::string& key, std::string* out) const {
    const YAML::Node v = n[key];
    if (!v) return;
    if (!v.IsScalar()) throw ConfigError(Where(v, key) + ": must be a string");
    *out = v.as<std::string>();
  }
  void Bool(const YAML::Node& n, const std::string& key, bool* out, const std::string& sec) const {
    Get(n, key, out, sec, 0, 0);
  }
};

std::string Resolve(const std::string& base, const std::string& p) {
  if (p.empty() || std::filesystem::path(p).is_absolute()) return p;
  return (std::filesystem::path(base) / p).lexically_normal().string();
}

}  // namespace

void Validate(const WorldConfig& c, const std::string& s) {
  Range(s, "world.step_s", c.step_s, 0.0, 0.02, true);
  Range(s, "world.gravity_z", c.gravity_z, -100, 100);
  Range(s, "world.solver.iterations", c.solver.iterations, 1, 1000);
  Range(s, "world.solver.erp", c.solver.erp, 0, 1);
  Range(s, "world.solver.erp_joint_limit", c.solver.erp_joint_limit, 0, 1);
  Range(s, "world.solver.cfm", c.solver.cfm, 0, 1);
  Range(s, "world.solver.split_impulse_threshold", c.solver.split_impulse_threshold, -1, 0);
  Range(s, "world.solver.least_squares_residual", c.solver.least_squares_residual, 0, 1);
  Range(s, "world.collision_margin_m", c.collision_margin_m, 0, 0.05);
  Range(s, "world.contact_breaking_m", c.contact_breaking_m, 0, 0.1);
  Range(s, "world.manikin_friction", c.manikin_friction, 0, 10);
  Range(s, "world.manikin_restitution", c.manikin_restitution, 0, 1);
  Range(s, "world.joint_damping_scale", c.joint_damping_scale, 0, 100);
  Range(s, "world.max_joint_velocity", c.max_joint_velocity, 0, 1e4, true);
  Range(s, "world.solver.friction_directions", c.solver.friction_directions, 1, 2);
  if (c.broadphase != "dbvt" && c.broadphase != "sap" && c.broadphase != "simple")
    throw ConfigError(s + ": 'world.broadphase' = '" + c.broadphase + "': allowed dbvt, sap, simple");
}

NodeConfig ParseNodeConfig(const std::string& text, const std::string& source,
                           const std::string& base_dir) {
  NodeConfig c;
  c.source = source;
  Reader r{source};
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw ConfigError(source + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax: " + e.msg);
  }
  if (!root || root.IsNull()) return c;
  r.Keys(root, "", {"mode", "manikin", "scene", "bus", "lockstep", "max_steps", "world",
                    "posture_hold", "safe_hold"});
  if (root["mode"]) {
    std::string m;
    r.Str(root, "mode", &m);
    if (m == "realtime") c.mode = NodeConfig::Mode::kRealtime;
    else if (m == "lockstep") c.mode = NodeConfig::Mode::kLockstep;
    else throw ConfigError(r.Where(root["mode"], "mode") + " = '" + m +
                           "': allowed realtime, lockstep");
  }
  if (const YAML::Node n = root["manikin"]) {
    r.Keys(n, "manikin", {"urdf", "role_map", "stature_m", "mass_kg", "sex"});
    r.Str(n, "urdf", &c.urdf);
    r.Str(n, "role_map", &c.role_map);
    r.Get(n, "stature_m", &c.stature_m, "manikin", 0.5, 2.5);
    r.Get(n, "mass_kg", &c.mass_kg, "manikin", 10, 300);
    r.Str(n, "sex", &c.sex);
    if (c.sex != "male" && c.sex != "female")
      throw ConfigError(r.Where(n["sex"], "manikin.sex") + ": allowed male, female");
    c.urdf = Resolve(base_dir, c.urdf);
    c.role_map = Resolve(base_dir, c.role_map);
  }
  r.Str(root, "scene", &c.scene);
  c.scene = Resolve(base_dir, c.scene);
  if (const YAML::Node n = root["bus"]) {
    r.Keys(n, "bus", {"state_profile", "command_profile", "preview_rate_hz"});
    r.Str(n, "state_profile", &c.state_profile);
    r.Str(n, "command_profile", &c.command_profile);
    r.Get(n, "preview_rate_hz", &c.preview_rate_hz, "bus", 0, 1000);
  }
  if (const YAML::Node n = root["lockstep"]) {
    r.Keys(n, "lockstep", {"repeat_s", "timeout_s", "start_after", "start_readers",
                           "start_timeout_s", "schedule", "end_linger_s"});
    r.Get(n, "repeat_s", &c.lockstep_repeat_s, "lockstep", 0, 10, true);
    r.Get(n, "timeout_s", &c.lockstep_timeout_s, "lockstep", 0, 3600, true);
    if (const YAML::Node a = n["start_after"]) {
      if (!a.IsSequence())
        throw ConfigError(r.Where(a, "lockstep.start_after") + ": expected a list of service names");
      for (const auto& e : a) {
        const std::string name = e.as<std::string>();
        if (name.empty() || name.size() > 64)
          throw ConfigError(r.Where(e, "lockstep.start_after") + ": a service name of 1..64 characters");
        c.lockstep_start_after.push_back(name);
      }
    }
    double readers = c.lockstep_start_readers;
    r.Get(n, "start_readers", &readers, "lockstep", 0, 64);
    r.Get(n, "start_timeout_s", &c.lockstep_start_timeout_s, "lockstep", 0, 3600, true);
    r.Get(n, "end_linger_s", &c.lockstep_end_linger_s, "lockstep", 0, 60);
    if (readers != std::floor(readers))
      throw ConfigError(r.Where(n["start_readers"], "lockstep.start_readers") + ": an integer");
    c.lockstep_start_readers = static_cast<int>(readers);
    if (n["schedule"]) {
      std::string schedule;
      r.Str(n, "schedule", &schedule);
      if (schedule == "sequential") c.lockstep_schedule = NodeConfig::Schedule::kSequential;
      else if (schedule == "pipelined") c.lockstep_schedule = NodeConfig::Schedule::kPipelined;
      else throw ConfigError(r.Where(n["schedule"], "lockstep.schedule") + " = '" + schedule +
                             "': allowed sequential, pipelined");
    }
  }
  r.Get(root, "max_steps", &c.max_steps, "", 0, 1e15);
  if (const YAML::Node n = root["world"]) {
    r.Keys(n, "world", {"step_s", "gravity_z", "solver", "self_collision", "collision_margin_m",
                        "contact_breaking_m", "manikin_friction", "manikin_restitution",
                        "joint_damping_scale", "max_joint_velocity", "broadphase",
                        "use_joint_limits", "spherical_joints"});
    WorldConfig& w = c.world;
    r.Get(n, "step_s", &w.step_s, "world", 0, 0.02, true);
    r.Get(n, "gravity_z", &w.gravity_z, "world", -100, 100);
    r.Bool(n, "self_collision", &w.self_collision, "world");
    r.Get(n, "collision_margin_m", &w.collision_margin_m, "world", 0, 0.05);
    r.Get(n, "contact_breaking_m", &w.contact_breaking_m, "world", 0, 0.1);
    r.Get(n, "manikin_friction", &w.manikin_friction, "world", 0, 10);
    r.Get(n, "manikin_restitution", &w.manikin_restitution, "world", 0, 1);
    r.Get(n, "joint_damping_scale", &w.joint_damping_scale, "world", 0, 100);
    r.Get(n, "max_joint_velocity", &w.max_joint_velocity, "world", 0, 1e4, true);
    r.Bool(n, "use_joint_limits", &w.use_joint_limits, "world");
    r.Bool(n, "spherical_joints", &w.spherical_joints, "world");
    r.Str(n, "broadphase", &w.broadphase);
    if (const YAML::Node s = n["solver"]) {
      r.Keys(s, "world.solver", {"iterations", "erp", "erp_joint_limit", "cfm",
                                 "split_impulse", "split_impulse_threshold",
                                 "least_squares_residual", "friction_directions"});
      r.Get(s, "iterations", &w.solver.iterations, "world.solver", 1, 1000);
      r.Get(s, "erp", &w.solver.erp, "world.solver", 0, 1);
      r.Get(s, "erp_joint_limit", &w.solver.erp_joint_limit, "world.solver", 0, 1);
      r.Get(s, "cfm", &w.solver.cfm, "world.solver", 0, 1);
      r.Bool(s, "split_impulse", &w.solver.split_impulse, "world.solver");
      r.Get(s, "split_impulse_threshold", &w.solver.split_impulse_threshold, "world.solver", -1, 0);
      r.Get(s, "least_squares_residual", &w.solver.least_squares_residual, "world.solver", 0, 1);
      r.Get(s, "friction_directions", &w.solver.friction_directions, "world.solver", 1, 2);
    }
  }
  if (const YAML::Node n = root["posture_hold"]) {
    r.Keys(n, "posture_hold", {"enabled", "kp_per_effort", "kd_per_effort",
                               "gravity_compensation", "stance_compensation"});
    auto& p = c.posture_hold;
    r.Bool(n, "enabled", &p.enabled, "posture_hold");
    r.Get(n, "kp_per_effort", &p.kp_per_effort, "posture_hold", 0, 1e3);
    r.Get(n, "kd_per_effort", &p.kd_per_effort, "posture_hold", 0, 1e2);
    r.Bool(n, "gravity_compensation", &p.gravity_compensation, "posture_hold");
    r.Bool(n, "stance_compensation", &p.stance_compensation, "posture_hold");
  }
  if (const YAML::Node n = root["safe_hold"]) {
    r.Keys(n, "safe_hold", {"stale_after_s", "kp_per_effort", "kd_per_effort", "resume_ramp_s"});
    auto& p = c.safe_hold;
    r.Get(n, "stale_after_s", &p.stale_after_s, "safe_hold", 0, 10, true);
    r.Get(n, "kp_per_effort", &p.kp_per_effort, "safe_hold", 0, 1e3);
    r.Get(n, "kd_per_effort", &p.kd_per_effort, "safe_hold", 0, 1e2);
    r.Get(n, "resume_ramp_s", &p.resume_ramp_s, "safe_hold", 0, 5);
  }
  Validate(c.world, source);
  return c;
}

NodeConfig LoadNodeConfig(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open config file");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string dir = std::filesystem::path(path).parent_path().string();
  return ParseNodeConfig(ss.str(), path, dir.empty() ? "." : dir);
}

}  // namespace vh::physics
