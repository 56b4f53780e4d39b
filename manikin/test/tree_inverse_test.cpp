// TreeInverse (the mass matrix inverted through its tree structure) against a dense
// Cholesky inverse of the same matrix and against the identity M M^-1 = I, on every test
// manikin (20, 41 and 76 DoF generated ones and the human-gazebo URDF when present) in
// random configurations.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <chrono>
#include <cstdio>

#include "test_models.h"
#include "vh/manikin/dynamics.h"
#include "vh/manikin/tree_inverse.h"

namespace vh::manikin {
namespace {

TEST(TreeInverse, MatchesDenseCholeskyInverse) {
  std::mt19937 rng(7);
  for (const auto& [name, m] : testing::AllModels()) {
    Data d(m);
    TreeInverse tree(m);
    ASSERT_EQ(tree.nv(), m.nv());
    // The parents form a tree with smaller indices: dof k's chain reaches 0.
    for (int k = 1; k < m.nv(); ++k) {
      ASSERT_GE(tree.parents()[k], 0) << name;
      ASSERT_LT(tree.parents()[k], k) << name;
    }
    Eigen::MatrixXd Minv(m.nv(), m.nv());
    double worst = 0.0, worst_id = 0.0, worst_id_dense = 0.0, worst_sym = 0.0;
    for (int trial = 0; trial < 20; ++trial) {
      Eigen::VectorXd q, v;
      testing::RandomState(m, rng, &q, &v);
      ComputeAll(m, d, q, v);
      ASSERT_TRUE(tree.Factor(d.M)) << name;
      tree.Inverse(Minv);
      const Eigen::MatrixXd dense = d.M.llt().solve(Eigen::MatrixXd::Identity(m.nv(), m.nv()));
      worst = std::max(worst, (Minv - dense).norm() / dense.norm());
      const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(m.nv(), m.nv());
      worst_id = std::max(worst_id, (d.M * Minv - I).norm());
      worst_id_dense = std::max(worst_id_dense, (d.M * dense - I).norm());
      worst_sym = std::max(worst_sym, (Minv - Minv.transpose()).norm() / Minv.norm());
    }
    std::printf("%-16s nv %2d: |Minv - dense| / |dense| %.2e, |M Minv - I| %.2e (dense Cholesky %.2e), "
                "asymmetry %.1e\n", name.c_str(), m.nv(), worst, worst_id, worst_id_dense, worst_sym);
    EXPECT_LT(worst, 1e-10) << name;
    EXPECT_LT(worst_id, 10 * worst_id_dense + 1e-12) << name;
    EXPECT_LT(worst_sym, 1e-13) << name;
  }
}

// M x = b solved through the tree (one vector, and several right-hand sides as the columns
// of a row-major matrix) against a dense Cholesky solve, and the residual M x - b.
TEST(TreeInverse, SolveMatchesDenseCholeskySolve) {
  std::mt19937 rng(11);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (const auto& [name, m] : testing::AllModels()) {
    Data d(m);
    TreeInverse tree(m);
    const int nv = m.nv();
    double worst = 0.0, worst_res = 0.0, worst_res_dense = 0.0;
    for (int trial = 0; trial < 10; ++trial) {
      Eigen::VectorXd q, v;
      testing::RandomState(m, rng, &q, &v);
      ComputeAll(m, d, q, v);
      ASSERT_TRUE(tree.Factor(d.M)) << name;
      TreeInverse::RowMajorMatrix B(nv, 7);
      for (int i = 0; i < B.size(); ++i) B.data()[i] = n01(rng);
      const Eigen::MatrixXd dense = d.M.llt().solve(Eigen::MatrixXd(B));
      TreeInverse::RowMajorMatrix X = B;
      tree.SolveColumnsInPlace(X);
      worst = std::max(worst, (Eigen::MatrixXd(X) - dense).norm() / dense.norm());
      worst_res = std::max(worst_res, (d.M * Eigen::MatrixXd(X) - Eigen::MatrixXd(B)).norm() / B.norm());
      worst_res_dense = std::max(worst_res_dense, (d.M * dense - Eigen::MatrixXd(B)).norm() / B.norm());
      for (int c = 0; c < B.cols(); ++c) {
        Eigen::VectorXd x = B.col(c);
        tree.SolveInPlace(x);
        worst = std::max(worst, (x - dense.col(c)).norm() / dense.col(c).norm());
      }
    }
    std::printf("%-16s nv %2d: |x - dense| / |dense| %.2e, |M x - b| / |b| %.2e (dense Cholesky %.2e)\n",
                name.c_str(), nv, worst, worst_res, worst_res_dense);
    EXPECT_LT(worst, 1e-10) << name;
    EXPECT_LT(worst_res, 10 * worst_res_dense + 1e-14) << name;
  }
}

// A matrix with the tree's sparsity but not positive definite is reported, not inverted.
TEST(TreeInverse, RejectsIndefiniteMatrix) {
  const Model m = testing::GeneratedModels().front().model;
  Data d(m);
  ComputeAll(m, d, m.NeutralConfiguration(), Eigen::VectorXd::Zero(m.nv()));
  TreeInverse tree(m);
  ASSERT_TRUE(tree.Factor(d.M));
  Eigen::MatrixXd bad = d.M;
  bad(m.nv() - 1, m.nv() - 1) = -1.0;
  EXPECT_FALSE(tree.Factor(bad));
  bad = d.M;
  bad(3, 3) = 0.0;
  bad.row(3).setZero();
  bad.col(3).setZero();
  EXPECT_FALSE(tree.Factor(bad));
}

}  // namespace
}  // namespace vh::manikin
