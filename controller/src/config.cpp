#include "vh/controller/config.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

namespace vh::controller {

namespace {

constexpr const char* kRoleNames[kNumTargetRoles] = {
    "pelvis", "torso", "head", "left_hand", "right_hand",
    "left_foot", "right_foot", "left_tool", "right_tool"};

[[noreturn]] void Fail(const std::string& source, const std::string& key, const std::string& msg) {
  throw ConfigError(source + ": " + key + ": " + msg);
}

struct Ctx {
  std::string source;
  std::string Where(const YAML::Node& n, const std::string& key) const {
    const auto m = n.Mark();
    if (m.line >= 0) return key + " (line " + std::to_string(m.line + 1) + ")";
    return key;
  }
};

void CheckKeys(const Ctx& c, const YAML::Node& n, const std::string& path,
               std::initializer_list<const char*> allowed) {
  if (!n.IsMap()) Fail(c.source, c.Where(n, path), "expected a mapping");
  std::set<std::string> ok(allowed.begin(), allowed.end());
  for (const auto& kv : n) {
    const std::string k = kv.first.as<std::string>();
    if (!ok.count(k)) {
      std::string list;
      for (const auto& a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
      Fail(c.source, c.Where(kv.first, path.empty() ? k : path + "." + k),
           "unknown key (allowed: " + list + ")");
    }
  }
}

double GetD(const Ctx& c, const YAML::Node& n, const std::string& path, double def, double lo,
            double hi) {
  if (!n) return def;
  double v;
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    Fail(c.source, c.Where(n, path), "expected a number");
  }
  if (!(v >= lo && v <= hi)) {
    std::ostringstream s;
    s << "value " << v << " out of range [" << lo << ", " << hi << "]";
    Fail(c.source, c.Where(n, path), s.str());
  }
  return v;
}

bool GetB(const Ctx& c, const YAML::Node& n, const std::string& path, bool def) {
  if (!n) return def;
  try {
    return n.as<bool>();
  } catch (const YAML::Exception&) {
    Fail(c.source, c.Where(n, path), "expected true or false");
  }
}

int GetI(const Ctx& c, const YAML::Node& n, const std::string& path, int def, int lo, int hi) {
  if (!n) return def;
  int v;
  try {
    v = n.as<int>();
  } catch (const YAML::Exception&) {
    Fail(c.source, c.Where(n, path), "expected an integer");
  }
  if (v < lo || v > hi) {
    Fail(c.source, c.Where(n, path),
         "value " + std::to_string(v) + " out of range [" + std::to_string(lo) + ", " +
             std::to_string(hi) + "]");
  }
  return v;
}

std::string GetS(const Ctx& c, const YAML::Node& n, const std::string& path, const std::string& def) {
  if (!n) return def;
  try {
    return n.as<std::string>();
  } catch (const YAML::Exception&) {
    Fail(c.source, c.Where(n, path), "expected a string");
  }
}

Eigen::Vector3d GetV3(const Ctx& c, const YAML::Node& n, const std::string& path,
                      const Eigen::Vector3d& def, double lo = -1e9, double hi = 1e9) {
  if (!n) return def;
  if (n.IsScalar()) {  // a scalar means the same value on the three axes
    const double v = GetD(c, n, path, 0, lo, hi);
    return Eigen::Vector3d::Constant(v);
  }
  if (!n.IsSequence() || n.size() != 3) Fail(c.source, c.Where(n, path), "expected [x, y, z]");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) v[i] = GetD(c, n[i], path + "[" + std::to_string(i) + "]", 0, lo, hi);
  return v;
}

Eigen::Matrix3d Rpy(const Eigen::Vector3d& rpy) {
  return (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Isometry3d GetPose(const Ctx& c, const YAML::Node& n, const std::string& path) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  if (!n) return X;
  CheckKeys(c, n, path, {"xyz", "rpy"});
  X.translation() = GetV3(c, n["xyz"], path + ".xyz", Eigen::Vector3d::Zero());
  X.linear() = Rpy(GetV3(c, n["rpy"], path + ".rpy", Eigen::Vector3d::Zero(), -10, 10));
  return X;
}

AxisGains GetGains(const Ctx& c, const YAML::Node& n, const std::string& path, const AxisGains& def) {
  if (!n) return def;
  CheckKeys(c, n, path, {"kp", "kd"});
  AxisGains g;
  g.kp = GetV3(c, n["kp"], path + ".kp", def.kp, 0, 1e7);
  g.kd = GetV3(c, n["kd"], path + ".kd", def.kd, 0, 1e6);
  return g;
}

int DefaultLevel(TargetRole r) {
  switch (r) {
    case TargetRole::kLeftFoot:
    case TargetRole::kRightFoot: return 0;
    case TargetRole::kLeftHand:
    case TargetRole::kRightHand:
    case TargetRole::kLeftTool:
    case TargetRole::kRightTool: return 2;
    default: return 3;
  }
}

TaskConfig MakeTask(const std::string& name, TargetRole role, double kp, double kd, double kr,
                    double kdr) {
  TaskConfig t;
  t.name = name;
  t.link = TargetRoleName(role);
  t.target = role;
  t.level = DefaultLevel(role);
  t.pos.kp.setConstant(kp);
  t.pos.kd.setConstant(kd);
  t.rot.kp.setConstant(kr);
  t.rot.kd.setConstant(kdr);
  return t;
}

}  // namespace

const char* TargetRoleName(TargetRole r) noexcept {
  const int i = static_cast<int>(r);
  return (i >= 0 && i < kNumTargetRoles) ? kRoleNames[i] : "unknown";
}

TargetRole TargetRoleFromName(const std::string& name) {
  for (int i = 0; i < kNumTargetRoles; ++i) {
    if (name == kRoleNames[i]) return static_cast<TargetRole>(i);
  }
  throw std::invalid_argument("unknown role '" + name +
                              "' (allowed: pelvis, torso, head, left_hand, right_hand, "
                              "left_foot, right_foot, left_tool, right_tool)");
}

ControllerConfig ControllerConfig::Defaults() {
  ControllerConfig c;
  c.tasks.push_back(MakeTask("left_foot", TargetRole::kLeftFoot, 2000, 80, 200, 8));
  c.tasks.push_back(MakeTask("right_foot", TargetRole::kRightFoot, 2000, 80, 200, 8));
  c.tasks.push_back(MakeTask("left_hand", TargetRole::kLeftHand, 300, 25, 5, 0.2));
  c.tasks.push_back(MakeTask("right_hand", TargetRole::kRightHand, 300, 25, 5, 0.2));
  c.tasks[2].max_force_N = c.tasks[3].max_force_N = 10;
  TaskConfig head = MakeTask("head", TargetRole::kHead, 100, 10, 10, 0.5);
  head.position = false;
  c.tasks.push_back(head);
  return c;
}

void Validate(const ControllerConfig& c) {
  const std::string& s = c.source;
  if (!(c.step_s > 0 && c.step_s <= 0.02)) Fail(s, "step_s", "out of range (0, 0.02]");
  if (!(c.tank_capacity_J >= 0 && c.tank_capacity_J <= 1e3)) Fail(s, "passivity.tank_capacity_J", "out of range [0, 1000]");
  if (!(c.tank_initial_J >= 0 && c.tank_initial_J <= c.tank_capacity_J))
    Fail(s, "passivity.tank_initial_J", "out of range [0, tank_capacity_J]");
  if (!(c.moment_length_m > 0 && c.moment_length_m <= 1)) Fail(s, "moment_length_m", "out of range (0, 1]");
  if (!(c.damping.ratio_threshold > 0 && c.damping.ratio_threshold < 1))
    Fail(s, "damping.ratio_threshold", "out of range (0, 1)");
  if (!(c.damping.max_damping > 0 && c.damping.max_damping <= 10))
    Fail(s, "damping.max_damping", "out of range (0, 10]");
  if (c.tasks.size() > 16) Fail(s, "tasks", "at most 16 tasks");
  if (c.guides.size() > 8) Fail(s, "guides", "at most 8 guides");
  std::set<std::string> names;
  for (const auto& t : c.tasks) {
    if (t.name.empty()) Fail(s, "tasks", "a task without a name");
    if (!names.insert(t.name).second) Fail(s, "tasks." + t.name, "duplicate task name");
    if (t.level < 0 || t.level > 15) Fail(s, "tasks." + t.name + ".level", "out of range [0, 15]");
    if (!t.position && !t.orientation) Fail(s, "tasks." + t.name, "neither position nor orientation");
    if ((t.pos.kp.array() < 0).any() || (t.pos.kd.array() < 0).any() ||
        (t.rot.kp.array() < 0).any() || (t.rot.kd.array() < 0).any())
      Fail(s, "tasks." + t.name, "gains must be >= 0");
  }
  std::set<std::string> gnames;
  for (const auto& g : c.guides) {
    if (!gnames.insert(g.name).second) Fail(s, "guides." + g.name, "duplicate guide name");
    if (!names.count(g.task)) Fail(s, "guides." + g.name + ".task", "unknown task '" + g.task + "'");
    if (!(g.fade_s >= 0 && g.fade_s <= 60)) Fail(s, "guides." + g.name + ".fade_s", "out of range [0, 60]");
    if (g.position == GuideConfig::Position::kNone && g.orientation == GuideConfig::Orientation::kNone)
      Fail(s, "guides." + g.name, "constrains nothing (position and orientation both none)");
    if (std::abs(g.direction.norm() - 1.0) > 1e-9) Fail(s, "guides." + g.name + ".direction", "must be unit");
    if (std::abs(g.aim_axis.norm() - 1.0) > 1e-9) Fail(s, "guides." + g.name + ".aim_axis", "must be unit");
    if (g.kp_pos < 0 || g.kd_pos < 0 || g.kp_rot < 0 || g.kd_rot < 0)
      Fail(s, "guides." + g.name, "gains must be >= 0");
  }
  if (c.posture.kp < 0 || c.posture.kd < 0) Fail(s, "posture", "gains must be >= 0");
  const auto& b = c.balance;
  if (!(b.margin_m >= 0 && b.margin_m <= 0.2)) Fail(s, "balance.margin_m", "out of range [0, 0.2]");
  if (!(b.brake_time_s >= 0 && b.brake_time_s <= 1)) Fail(s, "balance.brake_time_s", "out of range [0, 1]");
  if (!(b.activation_m > 0 && b.activation_m <= 1)) Fail(s, "balance.activation_m", "out of range (0, 1]");
  if (!(b.cop_margin_m >= 0 && b.cop_margin_m <= 0.1)) Fail(s, "balance.cop_margin_m", "out of range [0, 0.1]");
  if (!(b.min_normal_N >= 0 && b.min_normal_N <= 1e4)) Fail(s, "balance.min_normal_N", "out of range [0, 1e4]");
  if (!(b.friction >= 0.05 && b.friction <= 2)) Fail(s, "balance.friction", "out of range [0.05, 2]");
  if (!(b.joint_margin_rad >= 0 && b.joint_margin_rad <= 0.5)) Fail(s, "balance.joint_margin_rad", "out of range [0, 0.5]");
  if (!(b.joint_activation_rad >= 0 && b.joint_activation_rad <= 2)) Fail(s, "balance.joint_activation_rad", "out of range [0, 2]");
  if (!(b.joint_brake_time_s >= 0 && b.joint_brake_time_s <= 1)) Fail(s, "balance.joint_brake_time_s", "out of range [0, 1]");
  if (!(b.cfm >= 0 && b.cfm <= 1)) Fail(s, "balance.cfm", "out of range [0, 1]");
  if (!(b.cfm_contact >= 0 && b.cfm_contact <= 1)) Fail(s, "balance.cfm_contact", "out of range [0, 1]");
  if (!(b.normal_slack_N >= 1e-3 && b.normal_slack_N <= 1e4)) Fail(s, "balance.normal_slack_N", "out of range [1e-3, 1e4]");
  if (!(b.above_level >= 0 && b.above_level <= 15)) Fail(s, "balance.above_level", "out of range [0, 15]");
  if (c.exo.joints.size() > 8) Fail(s, "exo.joints", "at most 8 exo joints");
  if (!c.exo.task.empty() && !names.count(c.exo.task)) Fail(s, "exo.task", "unknown task '" + c.exo.task + "'");
}

ControllerConfig ParseControllerConfig(const std::string& text, const std::string& source) {
  Ctx c{source};
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source + ": line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  ControllerConfig cfg = ControllerConfig::Defaults();
  cfg.source = source;
  if (!root || root.IsNull()) return cfg;
  YAML::Node n = root["controller"] ? root["controller"] : root;
  if (root["controller"] && !root.IsMap()) Fail(source, "controller", "expected a mapping");
  CheckKeys(
      c, n, "",
      {"step_s", "gravity_compensation", "coriolis_compensation", "passivity", "moment_length_m",
       "moment_length_yaw_m", "damping", "tasks", "posture", "guides", "balance",
       "task_base_wrench", "stepping", "exo", "node", "stiffness_limit", "damping_limit"});
  cfg.stiffness_limit = GetD(c, n["stiffness_limit"], "stiffness_limit", cfg.stiffness_limit, 0, 4);
  cfg.damping_limit = GetD(c, n["damping_limit"], "damping_limit", cfg.damping_limit, 0, 2);
  cfg.step_s = GetD(c, n["step_s"], "step_s", cfg.step_s, 1e-6, 0.02);
  cfg.gravity_compensation = GetB(c, n["gravity_compensation"], "gravity_compensation", true);
  cfg.coriolis_compensation = GetB(c, n["coriolis_compensation"], "coriolis_compensation", false);
  {
    const std::string tb = GetS(c, n["task_base_wrench"], "task_base_wrench", "contacts");
    if (tb == "contacts") cfg.task_base_wrench = ControllerConfig::TaskBaseWrench::kContacts;
    else if (tb == "none") cfg.task_base_wrench = ControllerConfig::TaskBaseWrench::kNone;
    else Fail(source, c.Where(n["task_base_wrench"], "task_base_wrench"), "'" + tb + "' (allowed: contacts, none)");
  }
  cfg.moment_length_m = GetD(c, n["moment_length_m"], "moment_length_m", cfg.moment_length_m, 1e-3, 1);
  cfg.moment_length_yaw_m =
      GetD(c, n["moment_length_yaw_m"], "moment_length_yaw_m", cfg.moment_length_yaw_m, 0, 1);
  if (auto p = n["passivity"]) {
    CheckKeys(c, p, "passivity", {"tank_capacity_J", "tank_initial_J"});
    cfg.tank_capacity_J = GetD(c, p["tank_capacity_J"], "passivity.tank_capacity_J", cfg.tank_capacity_J, 0, 1e3);
    cfg.tank_initial_J = GetD(c, p["tank_initial_J"], "passivity.tank_initial_J", cfg.tank_initial_J, 0, 1e3);
  }
  if (auto d = n["damping"]) {
    CheckKeys(c, d, "damping", {"ratio_threshold", "max_damping"});
    cfg.damping.ratio_threshold = GetD(c, d["ratio_threshold"], "damping.ratio_threshold", cfg.damping.ratio_threshold, 1e-12, 0.999);
    cfg.damping.max_damping = GetD(c, d["max_damping"], "damping.max_damping", cfg.damping.max_damping, 1e-12, 10);
  }
  if (auto t = n["tasks"]) {
    if (!t.IsSequence()) Fail(source, c.Where(t, "tasks"), "expected a list");
    cfg.tasks.clear();
    for (std::size_t i = 0; i < t.size(); ++i) {
      const YAML::Node e = t[i];
      const std::string path = "tasks[" + std::to_string(i) + "]";
      CheckKeys(c, e, path, {"name", "link", "target", "frame", "offset_target", "hold", "level",
                             "position", "orientation", "max_force_N"});
      TaskConfig task;
      const std::string role = GetS(c, e["target"], path + ".target", "");
      if (role.empty()) Fail(source, c.Where(e, path + ".target"), "required");
      try {
        task.target = TargetRoleFromName(role);
      } catch (const std::invalid_argument& ex) {
        Fail(source, c.Where(e["target"], path + ".target"), ex.what());
      }
      task.name = GetS(c, e["name"], path + ".name", role);
      std::string dl = role;
      if (task.target == TargetRole::kLeftTool) dl = "left_hand";
      if (task.target == TargetRole::kRightTool) dl = "right_hand";
      task.link = GetS(c, e["link"], path + ".link", dl);
      task.X_link_task = GetPose(c, e["frame"], path + ".frame");
      task.offset_target = GetB(c, e["offset_target"], path + ".offset_target", true);
      task.hold = GetB(c, e["hold"], path + ".hold", false);
      task.max_force_N = GetD(c, e["max_force_N"], path + ".max_force_N", 0.0, 0, 1e5);
      task.level = GetI(c, e["level"], path + ".level", DefaultLevel(task.target), 0, 15);
      AxisGains zero;
      task.position = static_cast<bool>(e["position"]);
      task.orientation = static_cast<bool>(e["orientation"]);
      if (task.position && e["position"].IsScalar()) {
        task.position = GetB(c, e["position"], path + ".position", true);
        if (task.position) Fail(source, c.Where(e["position"], path + ".position"), "give {kp, kd} or false");
      } else if (task.position) {
        task.pos = GetGains(c, e["position"], path + ".position", zero);
      }
      if (task.orientation && e["orientation"].IsScalar()) {
        task.orientation = GetB(c, e["orientation"], path + ".orientation", true);
        if (task.orientation) Fail(source, c.Where(e["orientation"], path + ".orientation"), "give {kp, kd} or false");
      } else if (task.orientation) {
        task.rot = GetGains(c, e["orientation"], path + ".orientation", zero);
      }
      cfg.tasks.push_back(task);
    }
  }
  if (auto p = n["posture"]) {
    CheckKeys(c, p, "posture", {"enabled", "kp", "kd", "reference", "projected"});
    cfg.posture.projected = GetB(c, p["projected"], "posture.projected", true);
    cfg.posture.enabled = GetB(c, p["enabled"], "posture.enabled", true);
    cfg.posture.kp = GetD(c, p["kp"], "posture.kp", cfg.posture.kp, 0, 1e5);
    cfg.posture.kd = GetD(c, p["kd"], "posture.kd", cfg.posture.kd, 0, 1e4);
    if (auto r = p["reference"]) {
      if (!r.IsSequence()) Fail(source, c.Where(r, "posture.reference"), "expected a list of joint angles");
      for (std::size_t i = 0; i < r.size(); ++i)
        cfg.posture.reference.push_back(GetD(c, r[i], "posture.reference", 0, -10, 10));
    }
  }
  if (auto g = n["guides"]) {
    if (!g.IsSequence()) Fail(source, c.Where(g, "guides"), "expected a list");
    for (std::size_t i = 0; i < g.size(); ++i) {
      const YAML::Node e = g[i];
      const std::string path = "guides[" + std::to_string(i) + "]";
      CheckKeys(c, e, path, {"name", "task", "active", "fade_s", "position", "orientation"});
      GuideConfig gd;
      gd.name = GetS(c, e["name"], path + ".name", "");
      if (gd.name.empty()) Fail(source, c.Where(e, path + ".name"), "required");
      gd.task = GetS(c, e["task"], path + ".task", "");
      gd.active = GetB(c, e["active"], path + ".active", true);
      gd.fade_s = GetD(c, e["fade_s"], path + ".fade_s", gd.fade_s, 0, 60);
      if (auto p = e["position"]) {
        const std::string pp = path + ".position";
        CheckKeys(c, p, pp, {"type", "point", "direction", "normal", "kp", "kd"});
        const std::string type = GetS(c, p["type"], pp + ".type", "");
        if (type == "point") gd.position = GuideConfig::Position::kPoint;
        else if (type == "line") gd.position = GuideConfig::Position::kLine;
        else if (type == "plane") gd.position = GuideConfig::Position::kPlane;
        else Fail(source, c.Where(p, pp + ".type"), "'" + type + "' (allowed: point, line, plane)");
        gd.point = GetV3(c, p["point"], pp + ".point", gd.point);
        Eigen::Vector3d dir = GetV3(c, p[type == "plane" ? "normal" : "direction"], pp + ".direction", gd.direction);
        if (dir.norm() < 1e-9) Fail(source, c.Where(p, pp + ".direction"), "zero vector");
        gd.direction = dir.normalized();
        gd.kp_pos = GetD(c, p["kp"], pp + ".kp", gd.kp_pos, 0, 1e7);
        gd.kd_pos = GetD(c, p["kd"], pp + ".kd", gd.kd_pos, 0, 1e6);
      }
      if (auto o = e["orientation"]) {
        const std::string op = path + ".orientation";
        CheckKeys(c, o, op, {"type", "rpy", "axis", "point", "kp", "kd"});
        const std::string type = GetS(c, o["type"], op + ".type", "");
        if (type == "fixed") {
          gd.orientation = GuideConfig::Orientation::kFixed;
          gd.R_world_guide = Rpy(GetV3(c, o["rpy"], op + ".rpy", Eigen::Vector3d::Zero(), -10, 10));
        } else if (type == "aim") {
          gd.orientation = GuideConfig::Orientation::kAim;
          Eigen::Vector3d ax = GetV3(c, o["axis"], op + ".axis", gd.aim_axis);
          if (ax.norm() < 1e-9) Fail(source, c.Where(o, op + ".axis"), "zero vector");
          gd.aim_axis = ax.normalized();
          if (!o["point"]) Fail(source, c.Where(o, op + ".point"), "required for aim");
          gd.point = GetV3(c, o["point"], op + ".point", gd.point);
          if (gd.position != GuideConfig::Position::kNone)
            Fail(source, c.Where(o, op), "aim uses `point` as the aimed point: no position guide allowed with it");
        } else {
          Fail(source, c.Where(o, op + ".type"), "'" + type + "' (allowed: fixed, aim)");
        }
        gd.kp_rot = GetD(c, o["kp"], op + ".kp", gd.kp_rot, 0, 1e7);
        gd.kd_rot = GetD(c, o["kd"], op + ".kd", gd.kd_rot, 0, 1e6);
      }
      cfg.guides.push_back(gd);
    }
  }
  if (auto b = n["balance"]) {
    CheckKeys(c, b, "balance", {"enabled", "support", "margin_m", "brake_time_s", "activation_m",
                                "contact_rows", "distribute_feet_wrench", "cop_margin_m", "min_normal_N", "friction",
                                "joint_limit_rows", "joint_margin_rad", "joint_activation_rad", "joint_brake_time_s", "cfm", "cfm_contact", "normal_slack_N",
                                "above_level", "priority_over_tasks", "criterion"});
    cfg.balance.enabled = GetB(c, b["enabled"], "balance.enabled", true);
    const std::string sup = GetS(c, b["support"], "balance.support", "ellipse");
    if (sup == "ellipse") cfg.balance.support = BalanceConfig::Support::kEllipse;
    else if (sup == "polygon") cfg.balance.support = BalanceConfig::Support::kPolygon;
    else Fail(source, c.Where(b["support"], "balance.support"), "'" + sup + "' (allowed: ellipse, polygon)");
    cfg.balance.margin_m = GetD(c, b["margin_m"], "balance.margin_m", cfg.balance.margin_m, 0, 0.2);
    cfg.balance.brake_time_s = GetD(c, b["brake_time_s"], "balance.brake_time_s", cfg.balance.brake_time_s, 0, 1);
    cfg.balance.activation_m = GetD(c, b["activation_m"], "balance.activation_m", cfg.balance.activation_m, 1e-6, 1);
    cfg.balance.contact_rows = GetB(c, b["contact_rows"], "balance.contact_rows", cfg.balance.contact_rows);
    cfg.balance.distribute_feet_wrench = GetB(c, b["distribute_feet_wrench"], "balance.distribute_feet_wrench", cfg.balance.distribute_feet_wrench);
    cfg.balance.cop_margin_m = GetD(c, b["cop_margin_m"], "balance.cop_margin_m", cfg.balance.cop_margin_m, 0, 0.1);
    cfg.balance.min_normal_N = GetD(c, b["min_normal_N"], "balance.min_normal_N", cfg.balance.min_normal_N, 0, 1e4);
    cfg.balance.friction = GetD(c, b["friction"], "balance.friction", cfg.balance.friction, 0.05, 2);
    cfg.balance.joint_limit_rows = GetB(c, b["joint_limit_rows"], "balance.joint_limit_rows", cfg.balance.joint_limit_rows);
    cfg.balance.joint_margin_rad = GetD(c, b["joint_margin_rad"], "balance.joint_margin_rad", cfg.balance.joint_margin_rad, 0, 0.5);
    cfg.balance.cfm = GetD(c, b["cfm"], "balance.cfm", cfg.balance.cfm, 0, 1);
    cfg.balance.above_level = GetI(c, b["above_level"], "balance.above_level", cfg.balance.above_level, 0, 15);
    cfg.balance.priority_over_tasks = GetB(c, b["priority_over_tasks"], "balance.priority_over_tasks", cfg.balance.priority_over_tasks);
    const std::string crit = GetS(c, b["criterion"], "balance.criterion", "com");
    if (crit == "com") cfg.balance.criterion = BalanceConfig::Criterion::kCom;
    else if (crit == "capture_point") cfg.balance.criterion = BalanceConfig::Criterion::kCapturePoint;
    else Fail(source, c.Where(b["criterion"], "balance.criterion"), "'" + crit + "' (allowed: com, capture_point)");
    cfg.balance.normal_slack_N = GetD(c, b["normal_slack_N"], "balance.normal_slack_N", cfg.balance.normal_slack_N, 1e-3, 1e4);
    cfg.balance.cfm_contact = GetD(c, b["cfm_contact"], "balance.cfm_contact", cfg.balance.cfm_contact, 0, 1);
    cfg.balance.joint_activation_rad = GetD(c, b["joint_activation_rad"], "balance.joint_activation_rad", cfg.balance.joint_activation_rad, 0, 2);
    cfg.balance.joint_brake_time_s = GetD(c, b["joint_brake_time_s"], "balance.joint_brake_time_s", cfg.balance.joint_brake_time_s, 0, 1);
  }
  if (auto s = n["stepping"]) {
    CheckKeys(c, s, "stepping", {"enabled", "lift_height_m", "land_height_m", "off_speed_mps", "on_speed_mps",
                                 "dwell_s", "single_support_margin_m", "unload_s", "unload_max_s", "load_s",
                                 "min_swing_s", "max_swing_s", "lift_force_N", "swing_level", "swing_height_m",
                                 "swing_time_s", "scale", "max_forward_m", "max_backward_m", "min_width_m",
                                 "max_width_m", "use_capture_point", "pelvis_follow_mps", "pelvis_follow_accel_mps2", "pelvis_follow_com", "touchdown_fraction", "catch_after_s",
                                 "descend_mps", "descend_always"});
    auto& st = cfg.stepping;
    st.enabled = GetB(c, s["enabled"], "stepping.enabled", st.enabled);
    st.lift_height_m = GetD(c, s["lift_height_m"], "stepping.lift_height_m", st.lift_height_m, 0.005, 1);
    st.land_height_m = GetD(c, s["land_height_m"], "stepping.land_height_m", st.land_height_m, 0, 1);
    st.off_speed_mps = GetD(c, s["off_speed_mps"], "stepping.off_speed_mps", st.off_speed_mps, 0, 20);
    st.on_speed_mps = GetD(c, s["on_speed_mps"], "stepping.on_speed_mps", st.on_speed_mps, 0, 20);
    st.dwell_s = GetD(c, s["dwell_s"], "stepping.dwell_s", st.dwell_s, 0, 1);
    st.single_support_margin_m = GetD(c, s["single_support_margin_m"], "stepping.single_support_margin_m", st.single_support_margin_m, 0, 0.2);
    st.unload_s = GetD(c, s["unload_s"], "stepping.unload_s", st.unload_s, 0.001, 5);
    st.unload_max_s = GetD(c, s["unload_max_s"], "stepping.unload_max_s", st.unload_max_s, 0.001, 10);
    st.load_s = GetD(c, s["load_s"], "stepping.load_s", st.load_s, 0.001, 5);
    st.min_swing_s = GetD(c, s["min_swing_s"], "stepping.min_swing_s", st.min_swing_s, 0, 5);
    st.max_swing_s = GetD(c, s["max_swing_s"], "stepping.max_swing_s", st.max_swing_s, 0, 10);
    st.lift_force_N = GetD(c, s["lift_force_N"], "stepping.lift_force_N", st.lift_force_N, 0, 1e4);
    st.swing_level = static_cast<int>(GetD(c, s["swing_level"], "stepping.swing_level", st.swing_level, 0, 100));
    st.swing_height_m = GetD(c, s["swing_height_m"], "stepping.swing_height_m", st.swing_height_m, 0, 0.5);
    st.swing_time_s = GetD(c, s["swing_time_s"], "stepping.swing_time_s", st.swing_time_s, 0.05, 5);
    st.scale = GetD(c, s["scale"], "stepping.scale", st.scale, 0, 10);
    st.max_forward_m = GetD(c, s["max_forward_m"], "stepping.max_forward_m", st.max_forward_m, 0, 2);
    st.max_backward_m = GetD(c, s["max_backward_m"], "stepping.max_backward_m", st.max_backward_m, 0, 2);
    st.min_width_m = GetD(c, s["min_width_m"], "stepping.min_width_m", st.min_width_m, 0, 2);
    st.max_width_m = GetD(c, s["max_width_m"], "stepping.max_width_m", st.max_width_m, 0, 2);
    st.use_capture_point = GetB(c, s["use_capture_point"], "stepping.use_capture_point", st.use_capture_point);
    st.pelvis_follow_com = GetB(c, s["pelvis_follow_com"], "stepping.pelvis_follow_com", st.pelvis_follow_com);
    st.pelvis_follow_mps = GetD(c, s["pelvis_follow_mps"], "stepping.pelvis_follow_mps", st.pelvis_follow_mps, 0, 10);
    st.pelvis_follow_accel_mps2 = GetD(c, s["pelvis_follow_accel_mps2"], "stepping.pelvis_follow_accel_mps2",
                                       st.pelvis_follow_accel_mps2, 0, 100);
    st.touchdown_fraction = GetD(c, s["touchdown_fraction"], "stepping.touchdown_fraction", st.touchdown_fraction, 0, 1);
    st.catch_after_s = GetD(c, s["catch_after_s"], "stepping.catch_after_s", st.catch_after_s, 0, 1);
    st.descend_mps = GetD(c, s["descend_mps"], "stepping.descend_mps", st.descend_mps, 0, 5);
    st.descend_always = GetB(c, s["descend_always"], "stepping.descend_always", st.descend_always);
    if (st.max_width_m > 0 && st.max_width_m < st.min_width_m)
      Fail(source, c.Where(s["max_width_m"], "stepping.max_width_m"), "below stepping.min_width_m");
  }
  if (auto x = n["exo"]) {
    CheckKeys(c, x, "exo", {"task", "joints", "gain"});
    cfg.exo.task = GetS(c, x["task"], "exo.task", "");
    cfg.exo.gain = GetD(c, x["gain"], "exo.gain", 1.0, -1e3, 1e3);
    if (auto j = x["joints"]) {
      if (!j.IsSequence()) Fail(source, c.Where(j, "exo.joints"), "expected a list of joint names");
      for (std::size_t i = 0; i < j.size(); ++i) cfg.exo.joints.push_back(GetS(c, j[i], "exo.joints", ""));
    }
  }
  Validate(cfg);
  return cfg;
}

ControllerConfig LoadControllerConfig(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw ConfigError(path + ": cannot open the file");
  std::stringstream ss;
  ss << f.rdbuf();
  return ParseControllerConfig(ss.str(), path);
}

}  // namespace vh::controller
