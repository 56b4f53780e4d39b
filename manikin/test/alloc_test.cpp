// The real-time calls allocate nothing: counted by vh::alloc_counter (global operator new)
// and checked by Eigen itself (this binary compiles the manikin sources with
// EIGEN_RUNTIME_NO_MALLOC, so any Eigen heap allocation inside them asserts).
#include <gtest/gtest.h>

#include "test_models.h"
#include "vh/manikin/tree_inverse.h"
#include "vh/testing/alloc_counter.h"

namespace vh::manikin {
namespace {

TEST(Allocation, RealTimeCallsAllocateNothing) {
  std::vector<testing::NamedModel> models = testing::GeneratedModels();
  if (testing::HaveHumanGazebo()) {
    models.push_back({"human_gazebo", Model::FromUrdfFile(testing::HumanGazeboUrdf(),
                                                          testing::HumanGazeboRoles())});
  }
  std::mt19937 rng(31);
  for (const auto& [name, m] : models) {
    Data d(m);
    Eigen::VectorXd q, v, q_out(m.nq()), dv(m.nv());
    testing::RandomState(m, rng, &q, &v);
    Eigen::MatrixXd J(6, m.nv());
    Eigen::Matrix<double, 6, 1> a;
    Eigen::Vector3d ac;
    const int hand = m.RoleLink(Role::kLeftHand);
    TreeInverse tree(m);
    Eigen::MatrixXd Minv(m.nv(), m.nv());
    Eigen::internal::set_is_malloc_allowed(false);
    vh::testing::AllocationScope scope;
    ForwardKinematics(m, d, q, v);
    ForwardKinematics(m, d, q);
    ComputeCom(m, d);
    ComputeMassMatrix(m, d);
    ComputeBias(m, d);
    ComputeAll(m, d, q, v);
    for (Role r : {Role::kLeftHand, Role::kRightHand, Role::kLeftFoot, Role::kRightFoot}) {
      PointJacobian(m, d, m.RoleLink(r), Eigen::Vector3d(0.01, 0, 0), J);
      PointJdotV(m, d, m.RoleLink(r), Eigen::Vector3d(0.01, 0, 0), a);
    }
    LinkJacobian(m, d, hand, LinkFrame::kLocal, J);
    PointJacobian(m, d, hand, Eigen::Vector3d::Zero(), J.leftCols(m.nv()));
    ComJdotV(m, d, ac);
    Integrate(m, q, v, 1e-3, q_out);
    Difference(m, q, q_out, dv);
    const bool factored = tree.Factor(d.M);
    tree.Inverse(Minv);
    const auto count = scope.Count();
    Eigen::internal::set_is_malloc_allowed(true);
    EXPECT_EQ(count, 0u) << name;
    EXPECT_TRUE(d.M.allFinite());
    EXPECT_TRUE(factored) << name;
  }
}

}  // namespace
}  // namespace vh::manikin
