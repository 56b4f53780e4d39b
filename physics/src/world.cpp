// Bullet implementation of vh::physics::World (double precision, Featherstone multibody).
#include "vh/physics/world.h"

#include <btBulletCollisionCommon.h>
#include <btBulletDynamicsCommon.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <spdlog/spdlog.h>

#include "joint_limit.h"
#include "spherical_chain.h"

#include "vh/manikin/model.h"

#ifndef BT_USE_DOUBLE_PRECISION
#error "physics must be built against Bullet's double-precision libraries (TRAPS.md)"
#endif

namespace vh::physics {
namespace {

// Collision groups.
constexpr int kGroupManikin = 1 << 6;
constexpr int kGroupStatic = 1 << 7;
constexpr int kGroupDynamic = 1 << 8;
constexpr int kMaskAll = kGroupManikin | kGroupStatic | kGroupDynamic;

btVector3 Bt(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
Eigen::Vector3d Ei(const btVector3& v) { return {v.x(), v.y(), v.z()}; }
btQuaternion BtQ(const Eigen::Matrix3d& R) {
  const Eigen::Quaterniond q(R);
  return {q.x(), q.y(), q.z(), q.w()};
}
btTransform Bt(const Eigen::Isometry3d& X) {
  return btTransform(BtQ(X.linear()), Bt(Eigen::Vector3d(X.translation())));
}
Eigen::Isometry3d Ei(const btTransform& T) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  const btQuaternion q = T.getRotation();
  X.linear() = Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()).toRotationMatrix();
  X.translation() = Ei(T.getOrigin());
  return X;
}

// Principal axes of an inertia about the CoM: R (det +1, columns = axes in link frame)
// and the diagonal. Identity when the inertia is already diagonal.
void Principal(const Eigen::Matrix3d& I, Eigen::Matrix3d* R, Eigen::Vector3d* d) {
  const double off = std::abs(I(0, 1)) + std::abs(I(0, 2)) + std::abs(I(1, 2));
  if (off <= 1e-14 * std::max(1e-300, I.diagonal().cwiseAbs().maxCoeff())) {
    R->setIdentity();
    *d = I.diagonal();
    return;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(I);
  *R = es.eigenvectors();
  if (R->determinant() < 0) R->col(2) *= -1.0;
  *d = es.eigenvalues();
}

// Dummy links' colliders are flagged inert by the model (URDF name "*_inert"): they get
// collision group 0 / mask 0 (TRAPS: a link without a collider loses its constraints).
bool IsInert(const manikin::Collider& c) { return c.inert; }

// A massless link of a 3-revolute chain: tiny mass at its joint origin, no real collider.
constexpr double kMaxDummyMass = 1e-3;  // kg (the generator's dummies carry 1e-4)
bool IsDummy(const manikin::Link& l) {
  if (l.joint_type != manikin::JointType::kRevolute || l.dof < 0) return false;
  if (l.mass > kMaxDummyMass || l.com_link.norm() > 1e-9) return false;
  for (const auto& c : l.colliders)
    if (!IsInert(c)) return false;
  return true;
}
bool IsIdentity(const Eigen::Isometry3d& X) {
  return (X.matrix() - Eigen::Matrix4d::Identity()).norm() < 1e-12;
}

// Mass properties of rigidly joined bodies: total mass, CoM and inertia about it.
void Combine(double m0, const Eigen::Vector3d& c0, const Eigen::Matrix3d& I0, double m1,
             const Eigen::Vector3d& c1, const Eigen::Matrix3d& I1, double* m, Eigen::Vector3d* c,
             Eigen::Matrix3d* I) {
  *m = m0 + m1;
  *c = (m0 * c0 + m1 * c1) / *m;
  auto shift = [](double mass, const Eigen::Vector3d& r) {
    return Eigen::Matrix3d(mass *
                           (r.squaredNorm() * Eigen::Matrix3d::Identity() - r * r.transpose()));
  };
  *I = I0 + shift(m0, c0 - *c) + I1 + shift(m1, c1 - *c);
}

}  // namespace

struct World::Impl {
  const manikin::Model* model = nullptr;
  WorldConfig cfg;
  Scene scene;

  // Bullet objects, destroyed in reverse order in ~Impl.
  std::unique_ptr<btDefaultCollisionConfiguration> collision_config;
  std::unique_ptr<btCollisionDispatcher> dispatcher;
  std::unique_ptr<btBroadphaseInterface> broadphase;
  std::unique_ptr<btMultiBodyConstraintSolver> solver;
  std::unique_ptr<btMultiBodyDynamicsWorld> world;
  std::unique_ptr<btMultiBody> mb;
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btTriangleIndexVertexArray>> meshes;
  std::vector<std::vector<int>> mesh_indices;
  std::vector<std::vector<btScalar>> mesh_vertices;
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders;  // per multibody slot
  std::vector<std::unique_ptr<btMultiBodyConstraint>> limits;
  std::vector<std::unique_ptr<btDefaultMotionState>> motion_states;
  std::vector<std::unique_ptr<btRigidBody>> bodies;  // per object (floor, bodies); tools: null
  struct Filter;
  std::unique_ptr<btOverlapFilterCallback> filter;

  // Multibody slots: 0 = base (manikin link 0), 1..num_links-1 = manikin links, then tools.
  int num_links = 0;
  int num_slots = 0;
  std::vector<Eigen::Isometry3d> X_link_bullet;  // per slot: Bullet frame (CoM, principal)
  std::vector<double> slot_mass;
  std::vector<int> slot_body_id;                 // contact id of each slot
  std::vector<char> excluded;                    // num_slots^2 pair exclusion
  std::vector<int> dof_slot;                     // per dof
  std::vector<int> tool_slot;                    // per tool
  std::vector<Eigen::Isometry3d> X_object_bullet;  // per object: Bullet frame in object frame
  std::vector<int> object_slot;                  // per object: multibody slot (tools) or -1
  int num_objects = 0;

  // External forces: body id -> force/point.
  struct External { int body; Eigen::Vector3d f, p; };
  std::vector<External> externals;  // capacity reserved at Create
  static constexpr size_t kMaxExternal = 16;

  // Spherical links (WorldConfig::spherical_joints): a 3-revolute chain a -> b -> c with
  // massless a, b becomes one spherical Bullet link for slot c; a and b have no Bullet link
  // (slot_bl = kAbsorbed) and their mass is folded into c.
  static constexpr int kAbsorbed = -2;
  struct Chain {
    int slot[3];  // a, b, c (c: the segment)
    int dof[3];
    spherical::ChainJoint joint;
  };
  std::vector<Chain> chains;
  std::vector<int> slot_bl;     // per slot: Bullet link (-1 base) or kAbsorbed
  std::vector<int> slot_chain;  // per slot: chain index (a, b or c of it) or -1
  std::vector<int> dof_chain;   // per dof: chain index or -1
  std::vector<std::string> spherical_names;  // link c of each chain

  SimState state;
  WorldCounters counters;
  Eigen::VectorXd tau;  // nj

  btAlignedObjectArray<btVector3> tree_omega, tree_vel;  // num_slots, link frames

  ~Impl() {
    if (world) {
      for (auto& l : limits) world->removeMultiBodyConstraint(l.get());
      if (mb) world->removeMultiBody(mb.get());
      for (auto& c : colliders)
        if (c) world->removeCollisionObject(c.get());
      for (auto& b : bodies)
        if (b) world->removeRigidBody(b.get());
    }
    limits.clear();
    world.reset();
    colliders.clear();
    mb.reset();
    bodies.clear();
  }

  int BulletLink(int slot) const { return slot_bl[static_cast<size_t>(slot)]; }  // -1 = base
  void FindChains();
  void ReadState() noexcept;
  void ExtractContacts() noexcept;
  void ExcludeInitialOverlaps();
  std::vector<std::pair<int, int>> initial_overlaps;  // manikin link pairs excluded
};

struct World::Impl::Filter : btOverlapFilterCallback {
  const Impl* impl;
  explicit Filter(const Impl* i) : impl(i) {}
  bool needBroadphaseCollision(btBroadphaseProxy* p0, btBroadphaseProxy* p1) const override {
    if (!(p0->m_collisionFilterGroup & p1->m_collisionFilterMask) ||
        !(p1->m_collisionFilterGroup & p0->m_collisionFilterMask))
      return false;
    const auto* o0 = static_cast<const btCollisionObject*>(p0->m_clientObject);
    const auto* o1 = static_cast<const btCollisionObject*>(p1->m_clientObject);
    const int s0 = o0->getUserIndex2(), s1 = o1->getUserIndex2();
    if (s0 >= 0 && s1 >= 0) {  // both on the multibody
      if (!impl->cfg.self_collision) return false;
      return !impl->excluded[static_cast<size_t>(s0 * impl->num_slots + s1)];
    }
    return true;
  }
};

namespace {

// Bullet collision shape of a scene shape. Dynamic meshes become convex hulls.
btCollisionShape* MakeShape(World::Impl& w, const Shape& s, bool dynamic, double margin) {
  btCollisionShape* out = nullptr;
  switch (s.type) {
    case Shape::Type::kBox:
      out = new btBoxShape(Bt(Eigen::Vector3d(0.5 * s.size)));
      break;
    case Shape::Type::kSphere:
      out = new btSphereShape(s.size.x());
      break;
    case Shape::Type::kCapsule:
      out = new btCapsuleShapeZ(s.size.x(), s.size.y());
      break;
    case Shape::Type::kCylinder:
      out = new btCylinderShapeZ(btVector3(s.size.x(), s.size.x(), 0.5 * s.size.y()));
      break;
    case Shape::Type::kMesh:
      if (dynamic) {
        auto* hull = new btConvexHullShape();
        for (const auto& v : s.vertices) hull->addPoint(Bt(v), false);
        hull->recalcLocalAabb();
        out = hull;
      } else {
        w.mesh_indices.emplace_back();
        w.mesh_vertices.emplace_back();
        auto& idx = w.mesh_indices.back();
        auto& vtx = w.mesh_vertices.back();
        for (const auto& t : s.triangles) idx.insert(idx.end(), {t.x(), t.y(), t.z()});
        for (const auto& v : s.vertices) vtx.insert(vtx.end(), {v.x(), v.y(), v.z()});
        auto arr = std::make_unique<btTriangleIndexVertexArray>(
            static_cast<int>(s.triangles.size()), idx.data(), 3 * sizeof(int),
            static_cast<int>(s.vertices.size()), vtx.data(), 3 * sizeof(btScalar));
        out = new btBvhTriangleMeshShape(arr.get(), true);
        w.meshes.push_back(std::move(arr));
      }
      break;
  }
  out->setMargin(s.type == Shape::Type::kSphere || s.type == Shape::Type::kCapsule
                     ? out->getMargin()  // implicit radius: the margin is the radius
                     : margin);
  w.shapes.emplace_back(out);
  return out;
}

double Volume(const Shape& s) {
  switch (s.type) {
    case Shape::Type::kBox: return s.size.prod();
    case Shape::Type::kSphere: return 4.0 / 3.0 * M_PI * std::pow(s.size.x(), 3);
    case Shape::Type::kCapsule:
      return M_PI * s.size.x() * s.size.x() * (s.size.y() + 4.0 / 3.0 * s.size.x());
    case Shape::Type::kCylinder: return M_PI * s.size.x() * s.size.x() * s.size.y();
    case Shape::Type::kMesh: {
      double v = 0;  // signed tetrahedra volume; falls back to the bounding box
      for (const auto& t : s.triangles)
        v += s.vertices[t.x()].dot(s.vertices[t.y()].cross(s.vertices[t.z()])) / 6.0;
      if (std::abs(v) > 1e-12) return std::abs(v);
      Eigen::Vector3d lo = s.vertices[0], hi = s.vertices[0];
      for (const auto& p : s.vertices) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
      return std::max(1e-9, (hi - lo).prod());
    }
  }
  return 1.0;
}

// A compound of the shapes, re-centred on the principal frame of a uniform-density body.
// Returns the compound, its principal frame in the body frame and the inertia diagonal.
btCollisionShape* MakeBodyShape(World::Impl& w, const std::vector<Shape>& shapes, double mass,
                                bool dynamic, Eigen::Isometry3d* X_body_principal,
                                Eigen::Vector3d* inertia) {
  auto* compound = new btCompoundShape(false, static_cast<int>(shapes.size()));
  w.shapes.emplace_back(compound);
  std::vector<btScalar> masses;
  double vol = 0;
  for (const auto& s : shapes) vol += Volume(s);
  for (const auto& s : shapes) {
    compound->addChildShape(Bt(s.X_body_shape), MakeShape(w, s, dynamic, w.cfg.collision_margin_m));
    masses.push_back(mass > 0 ? mass * Volume(s) / vol : 1.0);
  }
  *X_body_principal = Eigen::Isometry3d::Identity();
  inertia->setZero();
  if (!dynamic) return compound;
  btTransform principal;
  btVector3 I;
  compound->calculatePrincipalAxisTransform(masses.data(), principal, I);
  *X_body_principal = Ei(principal);
  *inertia = Ei(I);
  // Re-express the children in the principal frame.
  auto* centred = new btCompoundShape(false, static_cast<int>(shapes.size()));
  w.shapes.emplace_back(centred);
  const btTransform inv = principal.inverse();
  for (int i = 0; i < compound->getNumChildShapes(); ++i)
    centred->addChildShape(inv * compound->getChildTransform(i), compound->getChildShape(i));
  return centred;
}

}  // namespace

World::World(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
World::~World() = default;

std::unique_ptr<World> World::Create(const manikin::Model& model, const Scene& scene,
                                     const WorldConfig& config) {
  try {
    Validate(config);
  } catch (const ConfigError& e) {
    throw std::invalid_argument(e.what());
  }
  auto w = std::make_unique<Impl>();
  w->model = &model;
  w->cfg = config;
  w->scene = scene;
  const int nl = model.num_links();
  const int nj = model.nj();
  if (nl < 1) throw std::invalid_argument("World::Create: model has no links");
  w->num_links = nl;
  w->num_slots = nl + static_cast<int>(scene.tools.size());

  // Tools name manikin links: check them before building anything.
  for (const auto& t : scene.tools)
    if (model.LinkIndex(t.link) < 0)
      throw SceneError(scene.source, t.line,
                       "tool '" + t.name + "': unknown manikin link '" + t.link + "'");

  w->collision_config = std::make_unique<btDefaultCollisionConfiguration>();
  w->dispatcher = std::make_unique<btCollisionDispatcher>(w->collision_config.get());
  if (config.broadphase == "sap")
    w->broadphase = std::make_unique<btAxisSweep3>(btVector3(-50, -50, -50), btVector3(50, 50, 50));
  else if (config.broadphase == "simple")
    w->broadphase = std::make_unique<btSimpleBroadphase>();
  else
    w->broadphase = std::make_unique<btDbvtBroadphase>();
  w->solver = std::make_unique<btMultiBodyConstraintSolver>();
  w->world = std::make_unique<btMultiBodyDynamicsWorld>(
      w->dispatcher.get(), w->broadphase.get(), w->solver.get(), w->collision_config.get());
  btMultiBodyDynamicsWorld& world = *w->world;
  world.setGravity(btVector3(0, 0, config.gravity_z));
  auto& si = world.getSolverInfo();
  si.m_numIterations = config.solver.iterations;
  si.m_erp = config.solver.erp;
  si.m_erp2 = config.solver.erp;
  si.m_frictionERP = config.solver.erp;
  si.m_globalCfm = config.solver.cfm;
  si.m_splitImpulse = config.solver.split_impulse ? 1 : 0;
  si.m_splitImpulsePenetrationThreshold = config.solver.split_impulse_threshold;
  si.m_leastSquaresResidualThreshold = config.solver.least_squares_residual;
  si.m_timeStep = config.step_s;
  si.m_solverMode = SOLVER_USE_WARMSTARTING | SOLVER_SIMD |
                    (config.solver.friction_directions == 2 ? SOLVER_USE_2_FRICTION_DIRECTIONS : 0);
  world.getDispatchInfo().m_deterministicOverlappingPairs = true;
  gContactBreakingThreshold = config.contact_breaking_m;

  // --- The multibody: Bullet frames sit at each link's CoM on its principal axes. ---
  const manikin::Link& root = model.link(0);
  w->X_link_bullet.resize(static_cast<size_t>(w->num_slots));
  w->slot_mass.resize(static_cast<size_t>(w->num_slots));
  w->slot_body_id.resize(static_cast<size_t>(w->num_slots));
  std::vector<Eigen::Vector3d> inertia(static_cast<size_t>(w->num_slots));
  for (int i = 0; i < nl; ++i) {
    const manikin::Link& l = model.link(i);
    Eigen::Matrix3d R;
    Principal(l.inertia_com, &R, &inertia[i]);
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = R;
    X.translation() = l.com_link;
    w->X_link_bullet[i] = X;
    w->slot_mass[i] = l.mass;
    w->slot_body_id[i] = i;
  }
  // Spherical links: fold the chains' dummy masses into their segment (at the pivot).
  w->slot_bl.resize(static_cast<size_t>(w->num_slots));
  w->slot_chain.assign(static_cast<size_t>(w->num_slots), -1);
  w->dof_chain.assign(static_cast<size_t>(nj), -1);
  if (config.spherical_joints && config.use_joint_limits) w->FindChains();
  for (size_t k = 0; k < w->chains.size(); ++k) {
    Impl::Chain& ch = w->chains[k];
    const manikin::Link& c = model.link(ch.slot[2]);
    double m = c.mass;
    Eigen::Vector3d com = c.com_link;
    Eigen::Matrix3d I = c.inertia_com;
    for (int d = 0; d < 2; ++d) {  // dummies: mass at the pivot = c's frame origin
      const manikin::Link& l = model.link(ch.slot[d]);
      Combine(m, com, I, l.mass, Eigen::Vector3d::Zero(), l.inertia_com, &m, &com, &I);
      w->slot_mass[static_cast<size_t>(ch.slot[d])] = 0.0;
      w->X_link_bullet[static_cast<size_t>(ch.slot[d])].setIdentity();
    }
    Eigen::Matrix3d R;
    Principal(I, &R, &inertia[static_cast<size_t>(ch.slot[2])]);
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = R;
    X.translation() = com;
    w->X_link_bullet[static_cast<size_t>(ch.slot[2])] = X;
    w->slot_mass[static_cast<size_t>(ch.slot[2])] = m;
    ch.joint.R_C_b = R;
  }
  {
    int next = -1;  // the base is Bullet link -1
    for (int s = 0; s < w->num_slots; ++s) {
      const int k = w->slot_chain[static_cast<size_t>(s)];
      const bool absorbed = k >= 0 && w->chains[static_cast<size_t>(k)].slot[2] != s;
      w->slot_bl[static_cast<size_t>(s)] = absorbed ? Impl::kAbsorbed : next++;
    }
  }
  const int num_bullet_links = 1 + *std::max_element(w->slot_bl.begin(), w->slot_bl.end());
  // Tools: mass properties from their shapes.
  std::vector<btCollisionShape*> tool_shape(scene.tools.size());
  for (size_t t = 0; t < scene.tools.size(); ++t) {
    const int s = nl + static_cast<int>(t);
    Eigen::Isometry3d X_tool_principal;
    tool_shape[t] = MakeBodyShape(*w, scene.tools[t].shapes, scene.tools[t].mass_kg, true,
                                  &X_tool_principal, &inertia[s]);
    // Slot frame convention: X_link_bullet for a tool is its principal frame in the TOOL frame.
    w->X_link_bullet[s] = X_tool_principal;
    w->slot_mass[s] = scene.tools[t].mass_kg;
  }

  w->mb = std::make_unique<btMultiBody>(num_bullet_links, root.mass, Bt(inertia[0]),
                                        /*fixedBase=*/false, /*canSleep=*/false);
  btMultiBody& mb = *w->mb;
  mb.setBaseWorldTransform(btTransform::getIdentity());
  w->dof_slot.assign(static_cast<size_t>(nj), -1);
  // Adds slot s with parent slot p, joint frame J given in the parent LINK frame (for tools
  // the parent link is the hand; X_link_bullet of the tool is in the tool = joint frame).
  auto add_link = [&](int s, int p, const Eigen::Isometry3d& X_plink_joint,
                      manikin::JointType type, const Eigen::Vector3d& axis_joint) {
    const Eigen::Isometry3d X_pb_j = w->X_link_bullet[p].inverse() * X_plink_joint;
    const Eigen::Isometry3d& X_j_b = w->X_link_bullet[s];
    const btQuaternion rot_parent_to_this = BtQ((X_pb_j.linear() * X_j_b.linear()).transpose());
    const btVector3 parent_com_to_pivot = Bt(Eigen::Vector3d(X_pb_j.translation()));
    const btVector3 pivot_to_com = Bt(Eigen::Vector3d(X_j_b.linear().transpose() * X_j_b.translation()));
    const btVector3 axis = Bt(Eigen::Vector3d(X_j_b.linear().transpose() * axis_joint));
    const int bl = w->BulletLink(s), bp = w->BulletLink(p);
    if (w->slot_chain[static_cast<size_t>(s)] >= 0) {  // c of a chain: X_plink_joint is a's
      mb.setupSpherical(bl, w->slot_mass[s], Bt(inertia[s]), bp, rot_parent_to_this,
                        parent_com_to_pivot, pivot_to_com, true);
      return;
    }
    switch (type) {
      case manikin::JointType::kRevolute:
        mb.setupRevolute(bl, w->slot_mass[s], Bt(inertia[s]), bp, rot_parent_to_this, axis,
                         parent_com_to_pivot, pivot_to_com, true);
        break;
      case manikin::JointType::kPrismatic:
        mb.setupPrismatic(bl, w->slot_mass[s], Bt(inertia[s]), bp, rot_parent_to_this, axis,
                          parent_com_to_pivot, pivot_to_com, true);
        break;
      default:
        mb.setupFixed(bl, w->slot_mass[s], Bt(inertia[s]), bp, rot_parent_to_this,
                      parent_com_to_pivot, pivot_to_com, true);
        break;
    }
  };
  for (int i = 1; i < nl; ++i) {
    const manikin::Link& l = model.link(i);
    if (l.joint_type == manikin::JointType::kFloating)
      throw std::invalid_argument("World::Create: link '" + l.name + "' has a floating joint");
    if (l.dof >= 0) w->dof_slot[static_cast<size_t>(l.dof)] = i;
    const int k = w->slot_chain[static_cast<size_t>(i)];
    if (k < 0) {
      add_link(i, l.parent, l.X_parent_joint, l.joint_type, l.axis);
    } else if (w->chains[static_cast<size_t>(k)].slot[2] == i) {
      const manikin::Link& a = model.link(w->chains[static_cast<size_t>(k)].slot[0]);
      add_link(i, a.parent, a.X_parent_joint, l.joint_type, l.axis);
    }
  }
  for (size_t t = 0; t < scene.tools.size(); ++t) {
    const Tool& tool = scene.tools[t];
    const int s = nl + static_cast<int>(t);
    add_link(s, model.LinkIndex(tool.link), tool.X_link_tool,
             tool.attachment == Tool::Attachment::kLimited ? manikin::JointType::kRevolute
                                                           : manikin::JointType::kFixed,
             tool.axis);
    w->tool_slot.push_back(s);
  }
  mb.finalizeMultiDof();
  mb.setLinearDamping(0.0);  // Bullet's default 0.04 (TRAPS); damping is modelled per joint
  mb.setAngularDamping(0.0);
  mb.setUseGyroTerm(true);
  mb.setMaxAppliedImpulse(1e6);
  mb.setMaxCoordinateVelocity(config.max_joint_velocity);
  mb.setHasSelfCollision(config.self_collision);
  mb.setCanSleep(false);
  world.addMultiBody(w->mb.get());

  // The overlap filter must be in place before the first collider is added: the dynamic
  // AABB tree pairs new proxies at insertion.
  w->excluded.assign(static_cast<size_t>(w->num_slots) * static_cast<size_t>(w->num_slots), 0);
  w->filter = std::make_unique<Impl::Filter>(w.get());
  world.getPairCache()->setOverlapFilterCallback(w->filter.get());

  // --- Colliders: every slot gets one (inert where the model has none, TRAPS). ---
  auto* inert_shape = new btSphereShape(0.001);
  w->shapes.emplace_back(inert_shape);
  w->colliders.resize(static_cast<size_t>(w->num_slots));
  std::vector<char> has_collider(static_cast<size_t>(w->num_slots), 1);  // tools: always
  for (int s = 0; s < nl; ++s) {
    has_collider[static_cast<size_t>(s)] = 0;
    for (const auto& c : model.link(s).colliders)
      if (!IsInert(c)) has_collider[static_cast<size_t>(s)] = 1;
  }
  // Self-collision exclusions: each slot with its nearest ancestor that has a collider
  // (dummy links in between do not make segments non-adjacent, TRAPS).
  auto parent_slot = [&](int s) {
    if (s < nl) return model.link(s).parent;
    return model.LinkIndex(scene.tools[static_cast<size_t>(s - nl)].link);
  };
  const size_t ns = static_cast<size_t>(w->num_slots);
  for (int s = 0; s < w->num_slots; ++s) {
    w->excluded[static_cast<size_t>(s) * ns + static_cast<size_t>(s)] = 1;
    int a = parent_slot(s);
    while (a >= 0 && !has_collider[static_cast<size_t>(a)]) a = parent_slot(a);
    if (a >= 0) {
      w->excluded[static_cast<size_t>(s) * ns + static_cast<size_t>(a)] = 1;
      w->excluded[static_cast<size_t>(a) * ns + static_cast<size_t>(s)] = 1;
    }
  }
  for (int s = 0; s < w->num_slots; ++s) {
    if (w->BulletLink(s) == Impl::kAbsorbed) continue;  // no Bullet link: no collider
    btCollisionShape* shape = nullptr;
    bool inert = true;
    double friction = config.manikin_friction, restitution = config.manikin_restitution;
    if (s < nl) {
      const manikin::Link& l = model.link(s);
      std::vector<const manikin::Collider*> real;
      for (const auto& c : l.colliders)
        if (!IsInert(c)) real.push_back(&c);
      if (!real.empty()) {
        auto* compound = new btCompoundShape(false, static_cast<int>(real.size()));
        w->shapes.emplace_back(compound);
        const Eigen::Isometry3d X_b_l = w->X_link_bullet[s].inverse();
        for (const auto* c : real) {
          Shape sh;
          sh.size = c->size;
          switch (c->shape) {
            case manikin::Collider::Shape::kBox: sh.type = Shape::Type::kBox; break;
            case manikin::Collider::Shape::kSphere: sh.type = Shape::Type::kSphere; break;
            case manikin::Collider::Shape::kCapsule: sh.type = Shape::Type::kCapsule; break;
            case manikin::Collider::Shape::kCylinder: sh.type = Shape::Type::kCylinder; break;
          }
          compound->addChildShape(Bt(X_b_l * c->X_link_shape),
                                  MakeShape(*w, sh, true, config.collision_margin_m));
        }
        shape = compound;
        inert = false;
      }
    } else {
      const Tool& tool = scene.tools[static_cast<size_t>(s - nl)];
      shape = tool_shape[static_cast<size_t>(s - nl)];
      inert = false;
      friction = tool.material.friction;
      restitution = tool.material.restitution;
    }
    if (!shape) shape = inert_shape;
    auto col = std::make_unique<btMultiBodyLinkCollider>(&mb, w->BulletLink(s));
    col->setCollisionShape(shape);
    col->setFriction(friction);
    col->setRestitution(restitution);
    col->setUserIndex2(s);  // multibody slot (the overlap filter reads it)
    col->setActivationState(DISABLE_DEACTIVATION);
    if (inert) world.addCollisionObject(col.get(), 0, 0);
    else world.addCollisionObject(col.get(), kGroupManikin, kMaskAll);
    if (s == 0) mb.setBaseCollider(col.get());
    else mb.getLink(w->BulletLink(s)).m_collider = col.get();
    w->colliders[static_cast<size_t>(s)] = std::move(col);
  }

  // --- Joint limits ---
  if (config.use_joint_limits) {
    auto add_limit = [&](int s, double lo, double hi) {
      auto c = std::make_unique<SpeculativeJointLimit>(&mb, w->BulletLink(s), lo, hi,
                                                      config.solver.erp_joint_limit);
      c->setMaxAppliedImpulse(1e6);
      world.addMultiBodyConstraint(c.get());
      w->limits.push_back(std::move(c));
    };
    for (int i = 1; i < nl; ++i) {
      const manikin::Link& l = model.link(i);
      if (w->slot_chain[static_cast<size_t>(i)] >= 0) continue;
      if (l.dof >= 0 && l.lower < l.upper) add_limit(i, l.lower, l.upper);
    }
    for (const Impl::Chain& ch : w->chains) {  // FindChains checked lower < upper
      Eigen::Vector3d lo, hi;
      for (int d = 0; d < 3; ++d) {
        lo(d) = model.link(ch.slot[d]).lower;
        hi(d) = model.link(ch.slot[d]).upper;
      }
      auto c = std::make_unique<SpeculativeChainLimit>(&mb, w->BulletLink(ch.slot[2]), &ch.joint,
                                                       lo, hi, config.solver.erp_joint_limit);
      c->setMaxAppliedImpulse(1e6);
      world.addMultiBodyConstraint(c.get());
      w->limits.push_back(std::move(c));
    }
    for (size_t t = 0; t < scene.tools.size(); ++t)
      if (scene.tools[t].attachment == Tool::Attachment::kLimited)
        add_limit(w->tool_slot[t], scene.tools[t].lower_rad, scene.tools[t].upper_rad);
  }

  // --- Objects: the floor, the scene's bodies, the tools ---
  SimState& st = w->state;
  auto add_object = [&](const std::string& name, bool dynamic, bool tool) {
    ObjectState o;
    o.name = name;
    o.id = kObjectIdBase + static_cast<int>(st.objects.size());
    o.dynamic = dynamic;
    o.tool = tool;
    st.objects.push_back(o);
    w->X_object_bullet.push_back(Eigen::Isometry3d::Identity());
    w->object_slot.push_back(-1);
    w->bodies.emplace_back();
    return static_cast<int>(st.objects.size()) - 1;
  };
  auto add_rigid = [&](int obj, btCollisionShape* shape, double mass, const Eigen::Vector3d& I,
                       const Eigen::Isometry3d& X_world_bullet, const Material& m) {
    btRigidBody::btRigidBodyConstructionInfo ci(mass, nullptr, shape, Bt(I));
    ci.m_startWorldTransform = Bt(X_world_bullet);
    ci.m_friction = m.friction;
    ci.m_restitution = m.restitution;
    ci.m_rollingFriction = m.rolling_friction;
    ci.m_linearDamping = 0;
    ci.m_angularDamping = 0;
    auto body = std::make_unique<btRigidBody>(ci);
    body->setUserIndex(kObjectIdBase + obj);
    body->setUserIndex2(-1);
    body->setActivationState(DISABLE_DEACTIVATION);
    if (mass > 0) world.addRigidBody(body.get(), kGroupDynamic, kMaskAll);
    else world.addRigidBody(body.get(), kGroupStatic, kGroupManikin | kGroupDynamic);
    w->bodies[static_cast<size_t>(obj)] = std::move(body);
  };
  if (scene.floor.enabled) {
    const int o = add_object("floor", false, false);
    auto* plane = new btStaticPlaneShape(btVector3(0, 0, 1), scene.floor.height_m);
    w->shapes.emplace_back(plane);
    add_rigid(o, plane, 0.0, Eigen::Vector3d::Zero(), Eigen::Isometry3d::Identity(),
              scene.floor.material);
  }
  for (const Body& b : scene.bodies) {
    const int o = add_object(b.name, b.dynamic(), false);
    Eigen::Isometry3d X_body_principal;
    Eigen::Vector3d I;
    btCollisionShape* shape = MakeBodyShape(*w, b.shapes, b.mass_kg, b.dynamic(),
                                            &X_body_principal, &I);
    w->X_object_bullet[static_cast<size_t>(o)] = X_body_principal;
    add_rigid(o, shape, b.mass_kg, I, b.X_world_body * X_body_principal, b.material);
  }
  for (size_t t = 0; t < scene.tools.size(); ++t) {
    const int o = add_object(scene.tools[t].name, true, true);
    const int s = w->tool_slot[t];
    w->object_slot[static_cast<size_t>(o)] = s;
    w->X_object_bullet[static_cast<size_t>(o)] = w->X_link_bullet[static_cast<size_t>(s)];
    w->slot_body_id[static_cast<size_t>(s)] = kObjectIdBase + o;
  }
  for (int s = 0; s < w->num_slots; ++s)
    if (w->colliders[static_cast<size_t>(s)])
      w->colliders[static_cast<size_t>(s)]->setUserIndex(w->slot_body_id[static_cast<size_t>(s)]);
  w->num_objects = static_cast<int>(st.objects.size());

  // --- State storage ---
  st.q = Eigen::VectorXd::Zero(model.nq());
  st.v = Eigen::VectorXd::Zero(model.nv());
  st.tau_applied = Eigen::VectorXd::Zero(nj);
  st.link_contact_force_N.assign(static_cast<size_t>(nl), Eigen::Vector3d::Zero());
  w->tau = Eigen::VectorXd::Zero(nj);
  w->externals.reserve(Impl::kMaxExternal);
  w->tree_omega.resize(w->num_slots);
  w->tree_vel.resize(w->num_slots);

  std::unique_ptr<World> out(new World(std::move(w)));
  out->Reset(model.NeutralConfiguration(), Eigen::VectorXd::Zero(model.nv()));
  if (config.self_collision) {
    out->impl_->ExcludeInitialOverlaps();
    out->Reset(model.NeutralConfiguration(), Eigen::VectorXd::Zero(model.nv()));
  }
  return out;
}

void World::Reset(const Eigen::Ref<const Eigen::VectorXd>& q,
                  const Eigen::Ref<const Eigen::VectorXd>& v) {
  Impl& w = *impl_;
  const manikin::Model& m = *w.model;
  if (q.size() != m.nq() || v.size() != m.nv())
    throw std::invalid_argument("World::Reset: q has size " + std::to_string(q.size()) +
                                " (want " + std::to_string(m.nq()) + "), v has size " +
                                std::to_string(v.size()) + " (want " + std::to_string(m.nv()) + ")");
  if (!q.allFinite() || !v.allFinite() || q.segment<4>(3).norm() < 1e-9)
    throw std::invalid_argument("World::Reset: non-finite state or zero quaternion");
  btMultiBody& mb = *w.mb;
  Eigen::Isometry3d X_world_base = Eigen::Isometry3d::Identity();
  X_world_base.translation() = q.head<3>();
  X_world_base.linear() =
      Eigen::Quaterniond(q(6), q(3), q(4), q(5)).normalized().toRotationMatrix();
  const Eigen::Isometry3d X_world_bb = X_world_base * w.X_link_bullet[0];
  mb.setBasePos(Bt(Eigen::Vector3d(X_world_bb.translation())));
  mb.setWorldToBaseRot(BtQ(X_world_bb.linear().transpose()));
  const Eigen::Vector3d omega = v.segment<3>(3);
  const Eigen::Vector3d v_com = v.head<3>() + omega.cross(X_world_bb.translation() - X_world_base.translation());
  mb.setBaseVel(Bt(v_com));
  mb.setBaseOmega(Bt(omega));
  for (int bl = 0; bl < mb.getNumLinks(); ++bl) {
    if (mb.getLink(bl).m_dofCount == 1) {
      mb.setJointPos(bl, 0.0);
      mb.setJointVel(bl, 0.0);
    }
  }
  for (int j = 0; j < m.nj(); ++j) {
    if (w.dof_chain[static_cast<size_t>(j)] >= 0) continue;
    const int bl = w.BulletLink(w.dof_slot[static_cast<size_t>(j)]);
    mb.setJointPos(bl, q(7 + j));
    mb.setJointVel(bl, v(6 + j));
  }
  for (const Impl::Chain& ch : w.chains) {
    Eigen::Vector3d qc, vc;
    for (int d = 0; d < 3; ++d) qc(d) = q(7 + ch.dof[d]), vc(d) = v(6 + ch.dof[d]);
    double quat[4], omega[3];
    ch.joint.ToJoint(qc, vc, quat, omega);
    mb.setJointPosMultiDof(w.BulletLink(ch.slot[2]), quat);
    mb.setJointVelMultiDof(w.BulletLink(ch.slot[2]), omega);
  }
  mb.clearForcesAndTorques();
  btAlignedObjectArray<btQuaternion> scratch_q;
  btAlignedObjectArray<btVector3> scratch_m;
  mb.forwardKinematics(scratch_q, scratch_m);
  mb.updateCollisionObjectWorldTransforms(scratch_q, scratch_m);

  // Objects back to their initial poses.
  size_t bi = 0;
  const size_t first_body = w.scene.floor.enabled ? 1 : 0;
  for (size_t o = first_body; o < first_body + w.scene.bodies.size(); ++o, ++bi) {
    const Body& b = w.scene.bodies[bi];
    btRigidBody* rb = w.bodies[o].get();
    rb->setWorldTransform(Bt(b.X_world_body * w.X_object_bullet[o]));
    if (rb->getMotionState()) rb->getMotionState()->setWorldTransform(rb->getWorldTransform());
    rb->setInterpolationWorldTransform(rb->getWorldTransform());
    rb->setLinearVelocity(Bt(b.linear_velocity));
    rb->setAngularVelocity(Bt(b.angular_velocity));
    rb->clearForces();
  }
  // Drop cached contacts (warm-start impulses) so a Reset run equals a fresh one.
  btOverlappingPairCache* pairs = w.world->getPairCache();
  for (int i = 0; i < w.world->getNumCollisionObjects(); ++i) {
    btCollisionObject* o = w.world->getCollisionObjectArray()[i];
    if (o->getBroadphaseHandle()) pairs->cleanProxyFromPairs(o->getBroadphaseHandle(), w.dispatcher.get());
    w.world->updateSingleAabb(o);
  }
  w.externals.clear();
  w.state.step = 0;
  w.state.time_s = 0.0;
  w.state.tau_applied.setZero();
  w.ReadState();
  w.state.num_contacts = 0;
  w.state.contacts_dropped = 0;
  for (auto& o : w.state.objects) o.contact_force_N.setZero();
  for (auto& f : w.state.link_contact_force_N) f.setZero();
}

// 3-revolute chains a -> b -> c that can be one spherical link: a and b massless (IsDummy),
// each the only child of its parent in the chain, b and c with identity joint frames (the
// three axes meet at a's joint origin), mutually orthogonal axes, and limits that keep the
// chain away from its singularity (|q2| <= kMaxMiddleAngle) and q1, q3 inside atan2's
// range. Chains that fail stay three revolutes (logged once).
void World::Impl::FindChains() {
  const manikin::Model& m = *model;
  const int nl = m.num_links();
  std::vector<int> children(static_cast<size_t>(nl), 0);
  for (int i = 1; i < nl; ++i) ++children[static_cast<size_t>(m.link(i).parent)];
  for (const Tool& t : scene.tools) ++children[static_cast<size_t>(m.LinkIndex(t.link))];
  for (int ic = 1; ic < nl; ++ic) {
    const manikin::Link& c = m.link(ic);
    if (c.joint_type != manikin::JointType::kRevolute || c.dof < 0 || IsDummy(c)) continue;
    const int ib = c.parent;
    if (ib <= 0 || !IsDummy(m.link(ib))) continue;
    const int ia = m.link(ib).parent;
    if (ia <= 0 || !IsDummy(m.link(ia))) continue;
    const manikin::Link& b = m.link(ib);
    const manikin::Link& a = m.link(ia);
    if (slot_chain[static_cast<size_t>(ia)] >= 0 || IsDummy(m.link(a.parent))) continue;
    std::string why;
    spherical::ChainAxes axes;
    if (children[static_cast<size_t>(ia)] != 1 || children[static_cast<size_t>(ib)] != 1)
      why = "a massless link has another child";
    else if (!IsIdentity(b.X_parent_joint) || !IsIdentity(c.X_parent_joint))
      why = "the axes do not meet in one point";
    else if (!spherical::MakeChainAxes(a.axis, b.axis, c.axis, &axes))
      why = "the axes are not mutually orthogonal";
    else if (!(a.lower < a.upper && b.lower < b.upper && c.lower < c.upper))
      why = "an angle has no limits";
    else if (std::max(-b.lower, b.upper) > spherical::kMaxMiddleAngle)
      why = "the middle angle's limits [" + std::to_string(b.lower) + ", " +
            std::to_string(b.upper) + "] rad reach within 20 deg of the singularity at +-pi/2";
    else if (std::max({-a.lower, a.upper, -c.lower, c.upper}) > spherical::kMaxOuterAngle)
      why = "an outer angle's limits reach +-pi";
    if (!why.empty()) {
      spdlog::info("physics: chain {} -> {} -> {} stays three revolutes: {}", a.name, b.name,
                   c.name, why);
      continue;
    }
    Chain ch;
    ch.slot[0] = ia, ch.slot[1] = ib, ch.slot[2] = ic;
    ch.dof[0] = a.dof, ch.dof[1] = b.dof, ch.dof[2] = c.dof;
    ch.joint.axes = axes;
    const int k = static_cast<int>(chains.size());
    for (int d = 0; d < 3; ++d) {
      slot_chain[static_cast<size_t>(ch.slot[d])] = k;
      dof_chain[static_cast<size_t>(ch.dof[d])] = k;
    }
    chains.push_back(ch);
    spherical_names.push_back(c.name);
  }
}

// Segments that already overlap in the neutral configuration (a hanging hand in a thick
// thigh) would be pushed apart violently at the first step: exclude those pairs.
void World::Impl::ExcludeInitialOverlaps() {
  world->performDiscreteCollisionDetection();
  const size_t ns = static_cast<size_t>(num_slots);
  for (int i = 0; i < dispatcher->getNumManifolds(); ++i) {
    const btPersistentManifold* man = dispatcher->getManifoldByIndexInternal(i);
    const int s0 = man->getBody0()->getUserIndex2(), s1 = man->getBody1()->getUserIndex2();
    if (s0 < 0 || s1 < 0) continue;
    bool overlap = false;
    for (int k = 0; k < man->getNumContacts(); ++k)
      overlap |= man->getContactPoint(k).getDistance() < 0.0;
    if (!overlap) continue;
    excluded[static_cast<size_t>(s0) * ns + static_cast<size_t>(s1)] = 1;
    excluded[static_cast<size_t>(s1) * ns + static_cast<size_t>(s0)] = 1;
    initial_overlaps.emplace_back(std::min(s0, s1), std::max(s0, s1));
  }
  btOverlappingPairCache* pairs = world->getPairCache();
  for (const auto& [a, b] : initial_overlaps) {
    btBroadphaseProxy* pa = colliders[static_cast<size_t>(a)]->getBroadphaseHandle();
    btBroadphaseProxy* pb = colliders[static_cast<size_t>(b)]->getBroadphaseHandle();
    pairs->removeOverlappingPair(pa, pb, dispatcher.get());
  }
  // Slots past the manikin's links are the tools' bodies.
  auto slot_name = [&](int s) {
    return s < model->num_links() ? model->link(s).name : "tool body #" + std::to_string(s - model->num_links());
  };
  for (const auto& [a, b] : initial_overlaps)
    spdlog::info("physics: {} and {} overlap in the neutral pose: no collision between them",
                 slot_name(a), slot_name(b));
}

void World::Impl::ReadState() noexcept {
  const btMultiBody& b = *mb;
  const manikin::Model& m = *model;
  // Base: Bullet tracks the CoM frame; the model's base is the link origin.
  const Eigen::Isometry3d X_world_bb = Ei(colliders[0]->getWorldTransform());
  const Eigen::Isometry3d X_world_base = X_world_bb * X_link_bullet[0].inverse();
  const Eigen::Quaterniond qb(X_world_base.linear());
  state.q.head<3>() = X_world_base.translation();
  state.q.segment<4>(3) << qb.x(), qb.y(), qb.z(), qb.w();
  const Eigen::Vector3d omega = Ei(b.getBaseOmega());
  state.v.head<3>() = Ei(b.getBaseVel()) - omega.cross(X_world_bb.translation() - X_world_base.translation());
  state.v.segment<3>(3) = omega;
  for (int j = 0; j < m.nj(); ++j) {
    if (dof_chain[static_cast<size_t>(j)] >= 0) continue;
    const int bl = BulletLink(dof_slot[static_cast<size_t>(j)]);
    state.q(7 + j) = b.getJointPos(bl);
    state.v(6 + j) = b.getJointVel(bl);
  }
  for (const Chain& ch : chains) {
    const int bl = BulletLink(ch.slot[2]);
    Eigen::Vector3d qc, vc;
    ch.joint.FromJoint(b.getJointPosMultiDof(bl), b.getJointVelMultiDof(bl), &qc, &vc, nullptr);
    for (int d = 0; d < 3; ++d) state.q(7 + ch.dof[d]) = qc(d), state.v(6 + ch.dof[d]) = vc(d);
  }
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  double mass = 0;
  for (int s = 0; s < num_links; ++s) {
    if (!colliders[static_cast<size_t>(s)]) continue;  // absorbed: mass folded into its segment
    c += slot_mass[static_cast<size_t>(s)] * Ei(colliders[static_cast<size_t>(s)]->getWorldTransform().getOrigin());
    mass += slot_mass[static_cast<size_t>(s)];
  }
  state.com = mass > 0 ? Eigen::Vector3d(c / mass) : state.q.head<3>();
  // Objects.
  if (!tool_slot.empty()) b.compTreeLinkVelocities(&tree_omega[0], &tree_vel[0]);
  for (int o = 0; o < num_objects; ++o) {
    ObjectState& os = state.objects[static_cast<size_t>(o)];
    const int s = object_slot[static_cast<size_t>(o)];
    Eigen::Isometry3d X_world_bullet;
    Eigen::Vector3d vel, w;
    if (s >= 0) {
      X_world_bullet = Ei(colliders[static_cast<size_t>(s)]->getWorldTransform());
      // compTreeLinkVelocities gives link-frame velocities of each Bullet frame (CoM).
      const btVector3& wl = tree_omega[BulletLink(s) + 1];
      const btVector3& vl = tree_vel[BulletLink(s) + 1];
      w = X_world_bullet.linear() * Ei(wl);
      vel = X_world_bullet.linear() * Ei(vl);
    } else {
      const btRigidBody* rb = bodies[static_cast<size_t>(o)].get();
      X_world_bullet = Ei(rb->getWorldTransform());
      vel = Ei(rb->getLinearVelocity());
      w = Ei(rb->getAngularVelocity());
    }
    os.X_world_object = X_world_bullet * X_object_bullet[static_cast<size_t>(o)].inverse();
    os.angular_velocity = w;
    os.linear_velocity = vel - w.cross(X_world_bullet.translation() - os.X_world_object.translation());
  }
}

void World::Impl::ExtractContacts() noexcept {
  const double inv_dt = 1.0 / cfg.step_s;
  int n = 0, dropped = 0;
  for (auto& o : state.objects) o.contact_force_N.setZero();
  for (auto& f : state.link_contact_force_N) f.setZero();
  auto add_force = [&](int id, const Eigen::Vector3d& f) {
    if (id >= kObjectIdBase && id < kObjectIdBase + num_objects)
      state.objects[static_cast<size_t>(id - kObjectIdBase)].contact_force_N += f;
    else if (id >= 0 && id < num_links)
      state.link_contact_force_N[static_cast<size_t>(id)] += f;
  };
  const int nm = dispatcher->getNumManifolds();
  for (int i = 0; i < nm; ++i) {
    const btPersistentManifold* man = dispatcher->getManifoldByIndexInternal(i);
    const int a = man->getBody0()->getUserIndex();
    const int b = man->getBody1()->getUserIndex();
    for (int k = 0; k < man->getNumContacts(); ++k) {
      const btManifoldPoint& pt = man->getContactPoint(k);
      if (pt.getDistance() > 0.0 && pt.m_appliedImpulse <= 0.0) continue;  // not touching
      const Eigen::Vector3d nrm = Ei(pt.m_normalWorldOnB);
      const double fn = pt.m_appliedImpulse * inv_dt;
      const Eigen::Vector3d ff =
          (pt.m_appliedImpulseLateral1 * Ei(pt.m_lateralFrictionDir1) +
           pt.m_appliedImpulseLateral2 * Ei(pt.m_lateralFrictionDir2)) * inv_dt;
      const Eigen::Vector3d f_on_a = fn * nrm + ff;
      add_force(a, f_on_a);
      add_force(b, -f_on_a);
      if (n >= kMaxContacts) {
        ++dropped;
        continue;
      }
      Contact& c = state.contacts[static_cast<size_t>(n++)];
      c.body_a = a;
      c.body_b = b;
      c.point = Ei(pt.m_positionWorldOnB);
      c.normal = nrm;
      c.normal_force_N = fn;
      c.friction_force_N = ff;
      c.penetration_m = std::max(0.0, -static_cast<double>(pt.getDistance()));
    }
  }
  state.num_contacts = n;
  state.contacts_dropped = dropped;
  counters.contacts_dropped += static_cast<uint64_t>(dropped);
}

StepStatus World::Step(const Eigen::Ref<const Eigen::VectorXd>& tau_joint) noexcept {
  Impl& w = *impl_;
  const manikin::Model& m = *w.model;
  StepStatus status = StepStatus::kOk;
  const int nj = m.nj();
  if (tau_joint.size() != nj || !tau_joint.allFinite()) {
    w.tau.setZero();
    status = StepStatus::kRejectedTorque;
    ++w.counters.rejected_torques;
  } else {
    w.tau = tau_joint;
  }
  const Eigen::VectorXd& limit = m.effort_limits();
  bool clamped = false;
  for (int j = 0; j < nj; ++j) {
    const double t = std::clamp(w.tau(j), -limit(j), limit(j));
    clamped |= t != w.tau(j);
    w.tau(j) = t;
  }
  if (clamped) ++w.counters.clamped_torques;
  w.state.tau_applied = w.tau;

  btMultiBody& mb = *w.mb;
  mb.clearForcesAndTorques();
  const Eigen::VectorXd& damping = m.damping();
  for (int j = 0; j < nj; ++j) {
    if (w.dof_chain[static_cast<size_t>(j)] >= 0) continue;
    const int bl = w.BulletLink(w.dof_slot[static_cast<size_t>(j)]);
    mb.addJointTorque(bl, w.tau(j) - w.cfg.joint_damping_scale * damping(j) * mb.getJointVel(bl));
  }
  // Spherical links: the chain's three torques as the joint's generalized force of equal
  // power, tau_b = (E^-1 R_C_b)^T tau_rev (spherical_chain.h).
  for (const Impl::Chain& ch : w.chains) {
    const int bl = w.BulletLink(ch.slot[2]);
    Eigen::Vector3d qc, vc;
    Eigen::Matrix3d rate_rows;
    ch.joint.FromJoint(mb.getJointPosMultiDof(bl), mb.getJointVelMultiDof(bl), &qc, &vc,
                       &rate_rows);
    Eigen::Vector3d tau_rev;
    for (int d = 0; d < 3; ++d)
      tau_rev(d) = w.tau(ch.dof[d]) - w.cfg.joint_damping_scale * damping(ch.dof[d]) * vc(d);
    const Eigen::Vector3d tau_b = rate_rows.transpose() * tau_rev;
    for (int d = 0; d < 3; ++d) mb.addJointTorqueMultiDof(bl, d, tau_b(d));
  }
  for (size_t t = 0; t < w.tool_slot.size(); ++t) {
    const Tool& tool = w.scene.tools[t];
    if (tool.attachment != Tool::Attachment::kLimited) continue;
    const int bl = w.BulletLink(w.tool_slot[t]);
    mb.addJointTorque(bl, -tool.damping_Nms * mb.getJointVel(bl));
  }
  for (const auto& e : w.externals) {
    if (e.body >= 0 && e.body < w.num_links) {
      // A force on a chain's massless link goes to the chain's segment (same point).
      int body = e.body;
      if (w.BulletLink(body) == Impl::kAbsorbed)
        body = w.chains[static_cast<size_t>(w.slot_chain[static_cast<size_t>(body)])].slot[2];
      const btVector3 com = w.colliders[static_cast<size_t>(body)]->getWorldTransform().getOrigin();
      const btVector3 torque = (Bt(e.p) - com).cross(Bt(e.f));
      if (body == 0) {
        mb.addBaseForce(Bt(e.f));
        mb.addBaseTorque(torque);
      } else {
        mb.addLinkForce(w.BulletLink(body), Bt(e.f));
        mb.addLinkTorque(w.BulletLink(body), torque);
      }
    } else {
      const int o = e.body - kObjectIdBase;
      const int s = w.object_slot[static_cast<size_t>(o)];
      if (s >= 0) {
        const btVector3 com = w.colliders[static_cast<size_t>(s)]->getWorldTransform().getOrigin();
        mb.addLinkForce(w.BulletLink(s), Bt(e.f));
        mb.addLinkTorque(w.BulletLink(s), (Bt(e.p) - com).cross(Bt(e.f)));
      } else if (btRigidBody* rb = w.bodies[static_cast<size_t>(o)].get(); rb && rb->getInvMass() > 0) {
        rb->applyForce(Bt(e.f), Bt(e.p) - rb->getCenterOfMassPosition());
      }
    }
  }

  w.world->stepSimulation(w.cfg.step_s, 0, w.cfg.step_s);
  ++w.state.step;
  ++w.counters.steps;
  w.state.time_s = static_cast<double>(w.state.step) * w.cfg.step_s;
  w.ReadState();
  w.ExtractContacts();
  if (!w.state.q.allFinite() || !w.state.v.allFinite()) {
    ++w.counters.diverged;
    return StepStatus::kDiverged;
  }
  return status;
}

const SimState& World::state() const noexcept { return impl_->state; }
const WorldCounters& World::counters() const noexcept { return impl_->counters; }
const manikin::Model& World::model() const noexcept { return *impl_->model; }
const WorldConfig& World::config() const noexcept { return impl_->cfg; }
const std::vector<std::string>& World::spherical_links() const noexcept {
  return impl_->spherical_names;
}

int World::ObjectIndex(const std::string& name) const {
  for (size_t i = 0; i < impl_->state.objects.size(); ++i)
    if (impl_->state.objects[i].name == name) return static_cast<int>(i);
  return -1;
}

bool World::SetExternalForce(int body, const Eigen::Vector3d& force_world,
                             const Eigen::Vector3d& point_world) noexcept {
  Impl& w = *impl_;
  const bool link = body >= 0 && body < w.num_links;
  const bool object = body >= kObjectIdBase && body < kObjectIdBase + w.num_objects;
  if (!link && !object) return false;
  for (auto& e : w.externals)
    if (e.body == body) {
      e.f = force_world;
      e.p = point_world;
      return true;
    }
  if (w.externals.size() >= Impl::kMaxExternal) return false;
  w.externals.push_back({body, force_world, point_world});
  return true;
}

void World::ClearExternalForces() noexcept { impl_->externals.clear(); }

Eigen::Isometry3d World::LinkPose(int link) const noexcept {
  const Impl& w = *impl_;
  if (link < 0 || link >= w.num_links) return Eigen::Isometry3d::Identity();
  if (w.BulletLink(link) == Impl::kAbsorbed) {  // a or b of a chain: its parent's pose x joint
    const manikin::Link& l = w.model->link(link);
    return LinkPose(l.parent) * l.X_parent_joint *
           Eigen::AngleAxisd(w.state.q(7 + l.dof), l.axis);
  }
  return Ei(w.colliders[static_cast<size_t>(link)]->getWorldTransform()) *
         w.X_link_bullet[static_cast<size_t>(link)].inverse();
}

}  // namespace vh::physics
