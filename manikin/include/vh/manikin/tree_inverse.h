#pragma once
// Inverse of the joint-space mass matrix through its tree structure (Featherstone, "Rigid
// Body Dynamics Algorithms", sec. 6.5): M = L^T D L with L unit lower triangular and
// L_kj != 0 only if dof j is an ancestor of dof k (no fill-in). Then L^-1 has the same
// sparsity, and M^-1 = Y D^-1 Y^T with Y = L^-1: column a of M^-1 is the sum, over the
// dofs k on a's chain to the root, of Y_ak / D_k times column k of Y (nonzero on k's
// subtree). For a humanoid (five chains off the torso) this costs about n^2 times the mean
// chain length multiply-adds (2e4 at 47 dofs) where a dense Cholesky and two triangular
// solves on the identity cost n^3 (1e5).
//
// The floating base's 6 dofs form a chain 0 <- 1 <- ... <- 5 (they couple with every dof),
// and each joint dof's parent is the dof of its nearest ancestor link that has one (5 for
// the links on the root).
//
// The solves (SolveInPlace, SolveColumnsInPlace) give M^-1 b without forming M^-1:
// x = L^-1 D^-1 L^-T b, one pass up the tree and one down, about 2 n times the mean chain
// length multiply-adds per right-hand side (~1000 at 41 dofs, the base's six dofs on every
// chain; M^-1 b with a formed M^-1 costs n^2 = 1700, forming it 2e4). With several
// right-hand sides as the columns of a row-major matrix, every update is a contiguous row
// axpy over all of them.
//
// Real-time: the constructor allocates; Factor(), Inverse() and the solves are noexcept
// and allocate nothing.
#include <Eigen/Core>
#include <vector>

#include "vh/manikin/model.h"

namespace vh::manikin {

class TreeInverse {
 public:
  explicit TreeInverse(const Model& model);

  using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  /// Factors M (nv x nv, symmetric; only the lower triangle is read) as L^T D L. False if a
  /// pivot is not positive (M not positive definite); the factor is then unusable.
  bool Factor(const Eigen::Ref<const Eigen::MatrixXd>& M) noexcept;
  /// Writes the full symmetric M^-1 of the last successful Factor() (computes L^-1 first).
  void Inverse(Eigen::Ref<Eigen::MatrixXd> Minv) noexcept;
  /// x <- M^-1 x (x: nv) with the last successful Factor(). RT-safe.
  void SolveInPlace(Eigen::Ref<Eigen::VectorXd> x) const noexcept;
  /// B <- M^-1 B (B: nv x m, row-major: each column one right-hand side). RT-safe.
  void SolveColumnsInPlace(Eigen::Ref<RowMajorMatrix> B) const noexcept;

  int nv() const noexcept { return nv_; }
  /// The parent dof of each dof (-1 for dof 0).
  const std::vector<int>& parents() const noexcept { return lambda_; }

 private:
  int nv_ = 0;
  std::vector<int> lambda_;
  std::vector<int> chain_begin_;  // dof k's chain (k, lambda(k), ..., 0) in chain_
  std::vector<int> chain_;
  Eigen::VectorXd rows_;   // L (below the diagonal) and D, row k along k's chain
  Eigen::VectorXd yrows_;  // L^-1, row k along k's chain
  Eigen::MatrixXd Y_;      // L^-1 dense (zero off the chains) for the column sums
  Eigen::VectorXd dinv_;
};

}  // namespace vh::manikin
