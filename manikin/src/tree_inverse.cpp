#include "vh/manikin/tree_inverse.h"

#include <stdexcept>

namespace vh::manikin {

TreeInverse::TreeInverse(const Model& model) : nv_(model.nv()) {
  lambda_.assign(static_cast<size_t>(nv_), -1);
  for (int k = 1; k < 6; ++k) lambda_[static_cast<size_t>(k)] = k - 1;
  const auto& links = model.links();
  for (int j = 0; j < model.nj(); ++j) {
    int l = links[static_cast<size_t>(model.DofLink(j))].parent;
    while (l > 0 && links[static_cast<size_t>(l)].dof < 0) l = links[static_cast<size_t>(l)].parent;
    const int p = l > 0 ? 6 + links[static_cast<size_t>(l)].dof : 5;
    if (p >= 6 + j) throw std::invalid_argument("TreeInverse: a joint's dof precedes its parent's");
    lambda_[static_cast<size_t>(6 + j)] = p;
  }
  chain_begin_.assign(static_cast<size_t>(nv_) + 1, 0);
  for (int k = 0; k < nv_; ++k) {
    chain_begin_[static_cast<size_t>(k)] = static_cast<int>(chain_.size());
    for (int i = k; i >= 0; i = lambda_[static_cast<size_t>(i)]) chain_.push_back(i);
  }
  chain_begin_[static_cast<size_t>(nv_)] = static_cast<int>(chain_.size());
  rows_.setZero(static_cast<Eigen::Index>(chain_.size()));
  yrows_.setZero(static_cast<Eigen::Index>(chain_.size()));
  Y_.setZero(nv_, nv_);
  dinv_.setZero(nv_);
}

// Row k of L (and of L^-1) is stored along k's chain: entry p is column chain(k)[p]. The
// chain of an ancestor i = chain(k)[p] is the tail chain(k)[p..], so every update below is a
// contiguous a*x + y on these compressed rows (no index chasing in the inner loops).
bool TreeInverse::Factor(const Eigen::Ref<const Eigen::MatrixXd>& M) noexcept {
  for (int k = 0; k < nv_; ++k) {
    const int b = chain_begin_[static_cast<size_t>(k)], e = chain_begin_[static_cast<size_t>(k) + 1];
    for (int c = b; c < e; ++c) rows_[c] = M(k, chain_[static_cast<size_t>(c)]);  // lower triangle
  }
  // RBDA Table 6.3 (LTDL), from the leaves up: for each ancestor i of k,
  // H_ij -= (H_ki / H_kk) H_kj over j on i's chain, then H_ki = H_ki / H_kk.
  for (int k = nv_ - 1; k >= 0; --k) {
    const int b = chain_begin_[static_cast<size_t>(k)], len = chain_begin_[static_cast<size_t>(k) + 1] - b;
    const double dk = rows_[b];
    if (!(dk > 0.0)) return false;
    double* rk = rows_.data() + b;
    for (int p = 1; p < len; ++p) {
      const int i = chain_[static_cast<size_t>(b + p)];
      double* ri = rows_.data() + chain_begin_[static_cast<size_t>(i)];
      const double a = rk[p] / dk;
      for (int q = p; q < len; ++q) ri[q - p] -= a * rk[q];
      rk[p] = a;
    }
  }
  return true;
}

void TreeInverse::Inverse(Eigen::Ref<Eigen::MatrixXd> Minv) noexcept {
  // Rows of Y = L^-1 (L Y = I, ancestors first): y_k = e_k - sum_{m anc k} L_km y_m.
  for (int k = 0; k < nv_; ++k) {
    const int b = chain_begin_[static_cast<size_t>(k)], len = chain_begin_[static_cast<size_t>(k) + 1] - b;
    dinv_[k] = 1.0 / rows_[b];
    double* yk = yrows_.data() + b;
    yk[0] = 1.0;
    for (int p = 1; p < len; ++p) yk[p] = 0.0;
    for (int p = 1; p < len; ++p) {
      const int m = chain_[static_cast<size_t>(b + p)];
      const double* ym = yrows_.data() + chain_begin_[static_cast<size_t>(m)];
      const double l = rows_[b + p];
      for (int q = p; q < len; ++q) yk[q] -= l * ym[q - p];
    }
    for (int p = 0; p < len; ++p) Y_(k, chain_[static_cast<size_t>(b + p)]) = yk[p];
  }
  // M^-1 = Y D^-1 Y^T: column a is sum over k on a's chain of Y_ak / D_k times column k of Y,
  // which is nonzero only on k's subtree (rows >= k).
  for (int a = 0; a < nv_; ++a) {
    auto col = Minv.col(a);
    col.setZero();
    for (int c = chain_begin_[static_cast<size_t>(a)]; c < chain_begin_[static_cast<size_t>(a) + 1]; ++c) {
      const int k = chain_[static_cast<size_t>(c)];
      col.tail(nv_ - k).noalias() += (Y_(a, k) * dinv_[k]) * Y_.col(k).tail(nv_ - k);
    }
  }
}

// M x = b as L^T D L x = b: u = L^-T b from the leaves up (once u_k is final, all its
// descendants having been done, it leaves b_j -= L_kj u_k on each ancestor j), u /= D, then
// x = L^-1 u from the root down (x_k = u_k - sum over ancestors j of L_kj x_j).
void TreeInverse::SolveInPlace(Eigen::Ref<Eigen::VectorXd> x) const noexcept {
  for (int k = nv_ - 1; k >= 0; --k) {
    const int b = chain_begin_[static_cast<size_t>(k)], e = chain_begin_[static_cast<size_t>(k) + 1];
    const double xk = x[k];
    for (int c = b + 1; c < e; ++c) x[chain_[static_cast<size_t>(c)]] -= rows_[c] * xk;
  }
  for (int k = 0; k < nv_; ++k) {
    const int b = chain_begin_[static_cast<size_t>(k)], e = chain_begin_[static_cast<size_t>(k) + 1];
    double s = x[k] / rows_[b];
    for (int c = b + 1; c < e; ++c) s -= rows_[c] * x[chain_[static_cast<size_t>(c)]];
    x[k] = s;
  }
}

void TreeInverse::SolveColumnsInPlace(Eigen::Ref<RowMajorMatrix> B) const noexcept {
  // Plain row loops (the rows are short: a few to a few dozen right-hand sides); a row still
  // zero on the way up (a dof no right-hand side reaches, e.g. off the task's chains) has
  // nothing to pass to its ancestors.
  const int m = static_cast<int>(B.cols());
  const Eigen::Index ld = B.outerStride();
  double* base = B.data();
  for (int k = nv_ - 1; k >= 0; --k) {
    const double* rk = base + k * ld;
    bool zero = true;
    for (int q = 0; q < m && zero; ++q) zero = rk[q] == 0.0;
    if (zero) continue;
    const int b = chain_begin_[static_cast<size_t>(k)], e = chain_begin_[static_cast<size_t>(k) + 1];
    for (int c = b + 1; c < e; ++c) {
      double* rj = base + chain_[static_cast<size_t>(c)] * ld;
      const double l = rows_[c];
      for (int q = 0; q < m; ++q) rj[q] -= l * rk[q];
    }
  }
  for (int k = 0; k < nv_; ++k) {
    const int b = chain_begin_[static_cast<size_t>(k)], e = chain_begin_[static_cast<size_t>(k) + 1];
    double* rk = base + k * ld;
    const double dinv = 1.0 / rows_[b];
    for (int q = 0; q < m; ++q) rk[q] *= dinv;
    for (int c = b + 1; c < e; ++c) {
      const double* rj = base + chain_[static_cast<size_t>(c)] * ld;
      const double l = rows_[c];
      for (int q = 0; q < m; ++q) rk[q] -= l * rj[q];
    }
  }
}

}  // namespace vh::manikin
