// vh-bench-dynamics: time per call of our dynamics vs MuJoCo 2.2.2 on the same manikin
// (exported with ToMjcf), in the same run. Prints a table and optionally writes JSON:
// {"name":"dynamics","results":[{"case","dof","ours_us","mujoco_us","ratio"}]}.
#include <mujoco/mujoco.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <random>

#include "vh/manikin/anthropometry.h"
#include "vh/manikin/dynamics.h"
#include "vh/manikin/mjcf.h"
#include "vh/manikin/tree_inverse.h"

namespace {

using namespace vh::manikin;

// Time per call [us] of two functions, measured in interleaved batches (ours, MuJoCo,
// ours, ...) so that both see the same machine load; the best of 9 batches each (the
// least disturbed; the machine is shared). Each batch runs about target_ms. The clock is
// the thread's CPU time (CLOCK_THREAD_CPUTIME_ID): equal to wall time on an idle core,
// and it does not count time the thread spends preempted on a loaded machine.
double NowUs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e6 + static_cast<double>(t.tv_nsec) * 1e-3;
}

std::pair<double, double> TimePairUs(const std::function<void()>& a, const std::function<void()>& b,
                                     double target_ms) {
  auto calibrate = [target_ms](const std::function<void()>& f) {
    for (int i = 0; i < 50; ++i) f();  // warm-up
    int n = 1;
    for (;;) {
      const double t0 = NowUs();
      for (int i = 0; i < n; ++i) f();
      const double ms = (NowUs() - t0) * 1e-3;
      if (ms > 0.1 * target_ms || n > (1 << 24)) return std::max(1, static_cast<int>(n * 10));
      n *= 2;
    }
  };
  auto batch = [](const std::function<void()>& f, int n) {
    const double t0 = NowUs();
    for (int i = 0; i < n; ++i) f();
    return (NowUs() - t0) / n;
  };
  const int na = calibrate(a), nb = calibrate(b);
  double best_a = 1e300, best_b = 1e300;
  for (int k = 0; k < 9; ++k) {
    best_a = std::min(best_a, batch(a, na));
    best_b = std::min(best_b, batch(b, nb));
  }
  return {best_a, best_b};
}

struct Row {
  std::string model, kase;
  int dof;
  double ours_us, mujoco_us;
};

volatile double g_sink = 0;

void Bench(const std::string& label, const Model& model, double target_ms, std::vector<Row>* rows) {
  // MuJoCo model from our export.
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("vh_bench_dynamics_" + std::to_string(::getpid()) + ".xml"))
                               .string();
  {
    MjcfOptions opt;
    opt.floor = false;
    std::ofstream(path) << ToMjcf(model, opt);
  }
  char err[1000] = "";
  mjModel* m = mj_loadXML(path.c_str(), nullptr, err, sizeof(err));
  std::filesystem::remove(path);
  if (m == nullptr) throw std::runtime_error("MuJoCo rejected the export of " + label + ": " + err);
  mjData* md = mj_makeData(m);

  // A random state inside the joint limits; the same one for both.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::VectorXd q = model.NeutralConfiguration(), v(model.nv());
  const Eigen::Quaterniond quat =
      Eigen::Quaterniond(1, 0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng)).normalized();
  q.segment<4>(3) << quat.x(), quat.y(), quat.z(), quat.w();
  for (int j = 0; j < model.nj(); ++j) {
    q[7 + j] = std::clamp(0.3 * u(rng), model.lower_limits()[j], model.upper_limits()[j]);
  }
  for (int k = 0; k < model.nv(); ++k) v[k] = u(rng);
  md->qpos[0] = q[0];
  md->qpos[1] = q[1];
  md->qpos[2] = q[2];
  md->qpos[3] = quat.w();
  md->qpos[4] = quat.x();
  md->qpos[5] = quat.y();
  md->qpos[6] = quat.z();
  for (int j = 0; j < model.nj(); ++j) {
    const int id = mj_name2id(m, mjOBJ_JOINT, model.joint_names()[j].c_str());
    md->qpos[m->jnt_qposadr[id]] = q[7 + j];
    md->qvel[m->jnt_dofadr[id]] = v[6 + j];
  }
  for (int k = 0; k < 6; ++k) md->qvel[k] = v[k];

  Data d(model);
  Eigen::MatrixXd J(6, model.nv());
  const std::array<int, 4> ee = {model.RoleLink(Role::kLeftHand), model.RoleLink(Role::kRightHand),
                                 model.RoleLink(Role::kLeftFoot), model.RoleLink(Role::kRightFoot)};
  std::array<int, 4> ee_body{};
  for (size_t i = 0; i < 4; ++i)
    ee_body[i] = mj_name2id(m, mjOBJ_BODY, model.link(ee[i]).name.c_str());
  std::vector<mjtNum> full(static_cast<size_t>(m->nv * m->nv)),
      jacp(static_cast<size_t>(3 * m->nv)), jacr(static_cast<size_t>(3 * m->nv)),
      jcom(static_cast<size_t>(3 * m->nv)), bias(static_cast<size_t>(m->nv));
  const mjtNum point[3] = {0, 0, 0};
  const int base_body = 1;

  auto add = [&](const char* kase, const std::function<void()>& ours,
                 const std::function<void()>& mj) {
    const auto [t_ours, t_mj] = TimePairUs(ours, mj, target_ms);
    rows->push_back({label, kase, model.nv(), t_ours, t_mj});
  };
  add(
      "fk",
      [&] {
        ForwardKinematics(model, d, q);
        g_sink = d.X_world_link.back().translation().x();
      },
      [&] {
        mj_kinematics(m, md);
        g_sink = md->xpos[3 * (m->nbody - 1)];
      });
  add(
      "fk_com",
      [&] {
        ForwardKinematics(model, d, q);
        ComputeCom(model, d);
        g_sink = d.J_com(0, 3);
      },
      [&] {
        mj_kinematics(m, md);
        mj_comPos(m, md);
        mj_jacSubtreeCom(m, md, jcom.data(), base_body);
        g_sink = jcom[3];
      });
  add(
      "mass_matrix",
      [&] {
        ForwardKinematics(model, d, q);
        ComputeMassMatrix(model, d);
        g_sink = d.M(6, 6);
      },
      [&] {
        mj_kinematics(m, md);
        mj_comPos(m, md);
        mj_crb(m, md);
        mj_fullM(m, full.data(), md->qM);
        g_sink = full[static_cast<size_t>(6 * m->nv + 6)];
      });
  add(
      "controller_set",
      [&] {
        ForwardKinematics(model, d, q, v);
        ComputeCom(model, d);
        ComputeMassMatrix(model, d);
        ComputeBias(model, d);
        for (int link : ee) {
          PointJacobian(model, d, link, Eigen::Vector3d::Zero(), J);
          g_sink = J(0, 6);
        }
      },
      [&] {
        mj_kinematics(m, md);
        mj_comPos(m, md);
        mj_jacSubtreeCom(m, md, jcom.data(), base_body);
        mj_crb(m, md);
        mj_fullM(m, full.data(), md->qM);
        mj_comVel(m, md);
        mj_rne(m, md, 0, bias.data());
        for (int b : ee_body) {
          mj_jac(m, md, jacp.data(), jacr.data(), point, b);
          g_sink = jacp[6];
        }
      });
  // M^-1 from M (both sides start from their assembled mass matrix, computed once here):
  // ours TreeInverse (tree LTDL + column sums), MuJoCo's sparse LTDL (mj_factorM) and
  // mj_solveM on the nv columns of the identity.
  ForwardKinematics(model, d, q);
  ComputeMassMatrix(model, d);
  mj_kinematics(m, md);
  mj_comPos(m, md);
  mj_crb(m, md);
  TreeInverse tree(model);
  Eigen::MatrixXd Minv(model.nv(), model.nv());
  std::vector<mjtNum> eye(static_cast<size_t>(m->nv * m->nv), 0.0), inv(eye.size());
  for (int i = 0; i < m->nv; ++i) eye[static_cast<size_t>(i * m->nv + i)] = 1.0;
  add(
      "mass_inverse",
      [&] {
        tree.Factor(d.M);
        tree.Inverse(Minv);
        g_sink = Minv(6, 6);
      },
      [&] {
        mj_factorM(m, md);
        mj_solveM(m, md, inv.data(), eye.data(), m->nv);
        g_sink = inv[static_cast<size_t>(6 * m->nv + 6)];
      });
  mj_deleteData(md);
  mj_deleteModel(m);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Time per call of the manikin dynamics (FK, FK + J_com, mass matrix, the\n"
      "controller's full set) at 20, 41 and 76 DoF, against MuJoCo 2.2.2 on the same\n"
      "model exported to MJCF. Single thread; no assertion on time."};
  std::string json_path;
  double target_ms = 20;
  app.add_option("--json", json_path, "also write the results as JSON to this file");
  app.add_option("--batch-ms", target_ms, "approximate duration of one timing batch [ms]");
  CLI11_PARSE(app, argc, argv);

  std::vector<std::pair<std::string, Model>> models;
  for (auto [name, k] :
       {std::pair{"reduced", Skeleton::kReduced}, std::pair{"standard", Skeleton::kStandard},
        std::pair{"extended", Skeleton::kExtended}}) {
    AnthropometricSpec s;
    s.skeleton = k;
    models.emplace_back(name, GenerateModel(s));
  }
  const std::string hg = std::string(VH_SHARED_DATA_DIR) + "/models/humanSubject04_48dof.urdf";
  if (std::filesystem::exists(hg)) models.emplace_back("human_gazebo", Model::FromUrdfFile(hg));

  std::vector<Row> rows;
  try {
    for (const auto& [name, model] : models) Bench(name, model, target_ms, &rows);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vh-bench-dynamics: %s\n", e.what());
    return 1;
  }
  std::printf("%-13s %-15s %4s %10s %10s %7s\n", "model", "case", "dof", "ours_us", "mujoco_us",
              "ratio");
  nlohmann::json results = nlohmann::json::array();
  for (const Row& r : rows) {
    const double ratio = r.ours_us / r.mujoco_us;
    std::printf("%-13s %-15s %4d %10.3f %10.3f %7.2f\n", r.model.c_str(), r.kase.c_str(), r.dof,
                r.ours_us, r.mujoco_us, ratio);
    results.push_back({{"case", r.kase},
                       {"model", r.model},
                       {"dof", r.dof},
                       {"ours_us", r.ours_us},
                       {"mujoco_us", r.mujoco_us},
                       {"ratio", ratio}});
  }
  if (!json_path.empty()) {
    std::ofstream out(json_path);
    out << nlohmann::json{{"name", "dynamics"}, {"results", results}}.dump(2) << "\n";
    if (!out) {
      std::fprintf(stderr, "vh-bench-dynamics: cannot write %s\n", json_path.c_str());
      return 1;
    }
  }
  return 0;
}
