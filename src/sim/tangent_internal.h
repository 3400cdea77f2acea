#pragma once
// The tangent stiffness K = -df/dx over the mobile degrees of freedom, in a sparse matrix whose
// pattern is fixed once per model (private to src/sim). Implicit Euler adds its mass and damping to
// the diagonal; the static solver uses K alone. Both factorise the same pattern.
#include <Eigen/CholmodSupport>
#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <array>
#include <vector>

#include "physface/model/face_model.h"

namespace physface {

struct TangentCache {
  const FaceModel* model = nullptr;
  std::vector<Index> dof_of_node;                  // node -> first mobile dof (-1 if fixed)
  Index n_dofs = 0;
  Eigen::SparseMatrix<Real> A;                     // the assembled matrix over mobile dofs (lower+upper)
  // value offsets into A.valuePtr() for every 3x3 block an element writes (-1: fixed node, skipped)
  std::vector<std::array<int, 4>> spring_block;    // blocks ii, jj, ij, ji
  std::vector<std::vector<int>> volume_block;      // n_nodes^2 blocks, row-major a*n+b
  std::vector<int> diag_block;                     // per node: block (n, n)
  std::vector<std::array<int, 2>> lid_block;       // per lid pair (u, l): blocks ul, lu
  Eigen::VectorXd rhs, dv, diag_inv;
  Eigen::ConjugateGradient<Eigen::SparseMatrix<Real>, Eigen::Lower | Eigen::Upper> cg;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<Real>> ldlt;
  bool ldlt_analyzed = false;
  // the static solver: supernodal Cholesky (its failure on a matrix that is not positive definite
  // is the test for an indefinite tangent); symbolic analysis once
  Eigen::CholmodDecomposition<Eigen::SparseMatrix<Real>, Eigen::Lower> cholesky;
  bool cholesky_analyzed = false;
  int last_iterations = 0;
};

/// The pattern of K for the model (every spring's and volume element's node pairs, and the diagonal).
TangentCache* build_tangent_cache(const FaceModel& model);

/// The scratch's tangent cache for `model`, built on first use and rebuilt when the scratch last
/// served another model (a different address or mobile-node count): a stale pattern would index
/// another model's blocks.
TangentCache& tangent_cache_for(const FaceModel& model, struct SimScratch& scratch);

/// Adds the 3x3 block B (times s) at the block whose (0,0) entry is at `off` (skipped if -1).
void add_tangent_block(TangentCache& c, int off, const Eigen::Matrix3d& B, Real s, Index col_dof);

/// Adds scale * K(x) into c.A. Projected (exact = false), each term's Hessian is positive
/// semi-definite: a spring's transverse (geometric) stiffness is clamped at zero where it is
/// compressed, a volume element contributes its Gauss-Newton part k_v/|V0| g g^T, a drive k_d I;
/// K is then positive semi-definite and a Newton step on it descends the potential energy. Exact,
/// the compressed springs' negative transverse stiffness and the volumes' own curvature
/// k_v/|V0| (V - V0) d2V/dx2 are kept: the true Hessian of the energy, possibly indefinite.
void add_tangent(const FaceModel& model, const Real* x, TangentCache& c, Real scale, bool exact = false);

}  // namespace physface
