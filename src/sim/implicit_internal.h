#pragma once
// Cached sparsity pattern for the linearised backward-Euler step (private to src/sim).
#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <array>
#include <vector>

#include "physface/model/face_model.h"
#include "physface/sim/sim_options.h"

namespace physface {

struct ImplicitCache {
  const FaceModel* model = nullptr;
  std::vector<Index> dof_of_node;                  // node -> first mobile dof (-1 if fixed)
  Index n_dofs = 0;
  Eigen::SparseMatrix<Real> A;                     // M + h*Gamma + h^2*K over mobile dofs (lower+upper)
  // value offsets into A.valuePtr() for every 3x3 block an element writes (-1: fixed node, skipped)
  std::vector<std::array<int, 4>> spring_block;    // blocks ii, jj, ij, ji
  std::vector<std::vector<int>> volume_block;      // n_nodes^2 blocks, row-major a*n+b
  std::vector<int> diag_block;                     // per node: block (n, n)
  Eigen::VectorXd rhs, dv, diag_inv;
  Eigen::ConjugateGradient<Eigen::SparseMatrix<Real>, Eigen::Lower | Eigen::Upper> cg;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<Real>> ldlt;
  bool ldlt_analyzed = false;
  int last_iterations = 0;
};

}  // namespace physface
