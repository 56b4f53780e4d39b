#pragma once
// Linear algebra of the priorities (DESIGN section 7): damped Cholesky factorisation of
// task-space inverse inertias and the dynamically consistent null-space projection
//     Jbar = W J^T (J W J^T)^-1,   N^T = I - J^T Jbar^T,
// where W is an inverse inertia: M^-1 for a free system, or the contact-consistent
// A = M^-1 - M^-1 Jc^T (Jc M^-1 Jc^T)^-1 Jc M^-1 when feet are held (the controller uses A,
// so that a lower level produces no acceleration of a higher one in the constrained system
// that physics simulates: J_high A N^T = 0).
//
// Damping near singularities: the Cholesky pivot of row k, p_k, is compared with the
// row's diagonal entry a_kk; r_k = p_k / a_kk in [0, 1] is the squared sine of the angle
// between row k and the rows above it (in the W metric). Below r_k < ratio_threshold the
// pivot is increased smoothly, p_k += a_kk * max_damping * (1 - r_k / ratio_threshold)^2,
// so a row that becomes dependent on higher rows (a conflicting lower task) fades out
// instead of exploding; rows well away from singularity are factorised exactly (the
// null-space property then holds to rounding). Because the factorisation has no pivoting,
// the leading r x r block of L factorises the leading r x r block of the matrix: one
// factorisation of the stacked levels serves every level's projector.
//
// Everything here is RT-safe (noexcept, no allocation once sized) unless marked setup.
#include <Eigen/Core>

namespace vh::controller {

struct DampingOptions {
  double ratio_threshold = 1e-3;  ///< pivot ratio below which damping starts, (0, 1)
  double max_damping = 1e-2;      ///< added pivot at ratio 0, relative to a_kk
};

/// In-place lower Cholesky of the symmetric PSD matrix A (lower triangle read and
/// overwritten with L; the strict upper triangle is left untouched): A + diag(eps) = L L^T.
/// `scale` is the floor used for all-zero rows (pivot = scale * 1e-12). Returns the number
/// of damped pivots. RT-safe.
int DampedCholesky(Eigen::Ref<Eigen::MatrixXd> A, const DampingOptions& options,
                   double scale) noexcept;

/// Solves (L L^T) x = b in place with the leading r x r block of L. RT-safe.
void CholeskySolveInPlace(const Eigen::Ref<const Eigen::MatrixXd>& L, int r,
                          Eigen::Ref<Eigen::VectorXd> x) noexcept;

/// Strict-priority projector for stacked task Jacobians J (rows ordered by priority) and
/// an inverse inertia W. Setup sizes it; Compute() factorises; Project() applies the
/// projector of the first `rows_above` rows to a generalized force.
class PriorityProjector {
 public:
  PriorityProjector() = default;
  /// Setup: capacity for up to max_rows task rows and n coordinates.
  PriorityProjector(int max_rows, int n);

  /// J: m x n (m <= max_rows), W: n x n symmetric PSD. Computes JW = J W and the damped
  /// factor of J W J^T. Returns the number of damped rows. RT-safe.
  int Compute(const Eigen::Ref<const Eigen::MatrixXd>& J, const Eigen::Ref<const Eigen::MatrixXd>& W,
              const DampingOptions& options) noexcept;
  /// The same with JW = J W given (m x n; e.g. computed without forming W). RT-safe.
  int ComputeWithJW(const Eigen::Ref<const Eigen::MatrixXd>& J, const Eigen::Ref<const Eigen::MatrixXd>& JW,
                    const DampingOptions& options) noexcept;

  /// g <- N_r^T g = g - J_r^T (J_r W J_r^T)^-1 J_r W g, J_r = first r rows of J. r = 0:
  /// no change. RT-safe.
  void Project(int rows_above, Eigen::Ref<Eigen::VectorXd> g) noexcept;

  /// Jbar_r = W J_r^T (J_r W J_r^T)^-1 (n x r), for tests and tools. Setup (allocates).
  Eigen::MatrixXd DynamicallyConsistentInverse(int rows_above) const;
  /// N_r^T = I - J_r^T Jbar_r^T (n x n). Setup (allocates).
  Eigen::MatrixXd NullSpaceProjectorTransposed(int rows_above) const;

  int rows() const noexcept { return m_; }
  const Eigen::MatrixXd& JW() const noexcept { return JW_; }  ///< first rows() rows valid

 private:
  int m_ = 0;
  int n_ = 0;
  Eigen::MatrixXd J_;    // max_rows x n (copy of the stacked Jacobian)
  Eigen::MatrixXd JW_;   // max_rows x n
  Eigen::MatrixXd L_;    // max_rows x max_rows, damped Cholesky of J W J^T
  Eigen::VectorXd y_;    // max_rows

  int Factorise(const DampingOptions& options) noexcept;  // L_ from J_, JW_
};

/// Damped least-squares pseudo-inverse J^+ = J^T (J J^T + lambda^2 I)^-1 (setup helper for
/// tests and tools; allocates).
Eigen::MatrixXd DampedPseudoInverse(const Eigen::Ref<const Eigen::MatrixXd>& J, double lambda);

}  // namespace vh::controller
