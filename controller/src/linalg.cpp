#include "vh/controller/linalg.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace vh::controller {

int DampedCholesky(Eigen::Ref<Eigen::MatrixXd> A, const DampingOptions& o, double scale) noexcept {
  const int n = static_cast<int>(A.rows());
  int damped = 0;
  const double floor = std::max(scale, 1e-300) * 1e-12;
  for (int k = 0; k < n; ++k) {
    const double akk = A(k, k);
    double p = akk;
    for (int j = 0; j < k; ++j) p -= A(k, j) * A(k, j);
    if (akk <= floor) {
      p = floor;
      ++damped;
    } else {
      const double r = std::max(0.0, p) / akk;
      if (r < o.ratio_threshold) {
        const double t = 1.0 - r / o.ratio_threshold;
        p = std::max(0.0, p) + akk * o.max_damping * t * t;
        p = std::max(p, floor);
        ++damped;
      }
    }
    const double lkk = std::sqrt(p);
    A(k, k) = lkk;
    for (int i = k + 1; i < n; ++i) {
      double s = A(i, k);
      for (int j = 0; j < k; ++j) s -= A(i, j) * A(k, j);
      A(i, k) = s / lkk;
    }
  }
  return damped;
}

void CholeskySolveInPlace(const Eigen::Ref<const Eigen::MatrixXd>& L, int r,
                          Eigen::Ref<Eigen::VectorXd> x) noexcept {
  auto Lr = L.topLeftCorner(r, r);
  auto xr = x.head(r);
  Lr.triangularView<Eigen::Lower>().solveInPlace(xr);
  Lr.transpose().triangularView<Eigen::Upper>().solveInPlace(xr);
}

PriorityProjector::PriorityProjector(int max_rows, int n) : m_(0), n_(n) {
  if (max_rows < 0 || n <= 0) throw std::invalid_argument("PriorityProjector: bad sizes");
  J_.setZero(max_rows, n);
  JW_.setZero(max_rows, n);
  L_.setZero(max_rows, max_rows);
  y_.setZero(max_rows);
}

int PriorityProjector::Compute(const Eigen::Ref<const Eigen::MatrixXd>& J,
                               const Eigen::Ref<const Eigen::MatrixXd>& W,
                               const DampingOptions& options) noexcept {
  m_ = static_cast<int>(std::min<Eigen::Index>(J.rows(), J_.rows()));
  if (m_ == 0) return 0;
  J_.topRows(m_) = J.topRows(m_);
  JW_.topRows(m_).noalias() = J.topRows(m_) * W;
  return Factorise(options);
}

int PriorityProjector::ComputeWithJW(const Eigen::Ref<const Eigen::MatrixXd>& J,
                                     const Eigen::Ref<const Eigen::MatrixXd>& JW,
                                     const DampingOptions& options) noexcept {
  m_ = static_cast<int>(std::min<Eigen::Index>(J.rows(), J_.rows()));
  if (m_ == 0) return 0;
  J_.topRows(m_) = J.topRows(m_);
  JW_.topRows(m_) = JW.topRows(m_);
  return Factorise(options);
}

int PriorityProjector::Factorise(const DampingOptions& options) noexcept {
  auto L = L_.topLeftCorner(m_, m_);
  L.noalias() = JW_.topRows(m_) * J_.topRows(m_).transpose();
  const double scale = L.diagonal().cwiseAbs().maxCoeff();
  return DampedCholesky(L, options, scale);
}

void PriorityProjector::Project(int r, Eigen::Ref<Eigen::VectorXd> g) noexcept {
  r = std::min(r, m_);
  if (r <= 0) return;
  auto y = y_.head(r);
  y.noalias() = JW_.topRows(r) * g;
  CholeskySolveInPlace(L_, r, y_);
  g.noalias() -= J_.topRows(r).transpose() * y;
}

Eigen::MatrixXd PriorityProjector::DynamicallyConsistentInverse(int r) const {
  r = std::min(r, m_);
  Eigen::MatrixXd out(n_, r);
  for (int c = 0; c < r; ++c) {
    Eigen::VectorXd e = Eigen::VectorXd::Zero(L_.rows());
    e[c] = 1.0;
    CholeskySolveInPlace(L_, r, e);
    out.col(c) = JW_.topRows(r).transpose() * e.head(r);
  }
  return out;
}

Eigen::MatrixXd PriorityProjector::NullSpaceProjectorTransposed(int r) const {
  r = std::min(r, m_);
  Eigen::MatrixXd N = Eigen::MatrixXd::Identity(n_, n_);
  if (r == 0) return N;
  N -= J_.topRows(r).transpose() * DynamicallyConsistentInverse(r).transpose();
  return N;
}

Eigen::MatrixXd DampedPseudoInverse(const Eigen::Ref<const Eigen::MatrixXd>& J, double lambda) {
  const Eigen::MatrixXd JJt =
      J * J.transpose() + lambda * lambda * Eigen::MatrixXd::Identity(J.rows(), J.rows());
  return J.transpose() * JJt.ldlt().solve(Eigen::MatrixXd::Identity(J.rows(), J.rows()));
}

}  // namespace vh::controller
