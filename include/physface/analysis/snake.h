#pragma once
// Discrete deformable contours ("snakes") of T&W90 §6.2, eq. 8-13, and the classic
// Kass-Witkin-Terzopoulos scheme of scikit-image's active_contour for cross-checks.
//
// A SnakeSet holds every contour of a frame in one node array, as the paper does: contours are
// separated by breaks (no tension or rigidity couples the last node of one to the first of the
// next). evolve_snake() integrates eq. 13 with the constant pentadiagonal matrix factored once per
// contour set and kept in the set between calls (and so between video frames).
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "physface/analysis/potential.h"
#include "physface/core/status.h"
#include "physface/core/types.h"

namespace physface {

using Matrix2X = Eigen::Matrix<Real, 2, Eigen::Dynamic>;

inline constexpr Real kDefaultSnakeTension = 1.0;   // T&W90 §6.5: a_i = 1.0
inline constexpr Real kDefaultSnakeRigidity = 0.5;  // T&W90 §6.5: b_i = 0.5

/// One contour: nodes [begin, begin + size) of the set, in order.
struct SnakeContour {
  Index begin = 0;
  Index size = 0;
  bool closed = false;       // the last node is joined to the first (by spring `begin + size - 1`)
  bool fixed_begin = false;  // open contours only: the first node does not move
  bool fixed_end = false;    // open contours only: the last node does not move
};

struct SnakeSolverCache;  // the factored matrix of eq. 13 (snake.cpp)

/// All contours of one frame. Units: pixels (x = column, y = row).
/// Spring i joins node i to the next node of its contour; for an open contour the spring at its
/// last node does not exist (its a, rest_length are ignored).
struct SnakeSet {
  Matrix2X x;                     // (2 x n_nodes) node positions x_i
  Eigen::VectorXd a;              // (n_nodes) tension a of spring i, eq. 9 (compression only in
                                  // the T&W model; tension alpha in the KWT model)
  Eigen::VectorXd b;              // (n_nodes) rigidity b_i of node i, eq. 10 (no effect at the
                                  // end nodes of open contours, which carry no curvature term)
  Eigen::VectorXd rest_length;    // (n_nodes) rest length l_i of spring i, eq. 8
  Matrix2X user_force;            // (2 x n_nodes) user forces f^u_i, eq. 12 (zero by default)
  /// (n_nodes) stiffness k_i of a spring from node i to anchor.col(i) (zero by default): the
  /// force k_i (anchor_i - x_i), beyond the paper, holds a contour to a prior such as a landmark
  /// detector's outline, so that on skin without make-up it cannot creep or lengthen. Implicit (on
  /// the matrix's diagonal): stable for any stiffness; a change of k refactors, a new anchor does not.
  Eigen::VectorXd anchor_stiffness;
  Matrix2X anchor;                // (2 x n_nodes) anchor positions
  std::vector<SnakeContour> contours;  // tile [0, n_nodes) in order

  /// Internal: the factorisation of eq. 13's matrix, reused while gamma/dt, the model, the contour
  /// layout and b (and a in the KWT model) stay the same; rebuilt automatically otherwise.
  std::shared_ptr<SnakeSolverCache> solver;
  int n_factorizations = 0;  // factorisations done for this set so far

  Index n_nodes() const { return static_cast<Index>(x.cols()); }

  /// Appends a contour through `points` (2 x m) with uniform tension and rigidity; rest lengths are
  /// the initial node separations (T&W90 §6.5). Returns its index in `contours`.
  Index add_contour(const Matrix2X& points, bool closed, Real tension = kDefaultSnakeTension,
                    Real rigidity = kDefaultSnakeRigidity);
  /// Sets every rest length to the current node separation.
  void reset_rest_lengths();
  /// Breaks the contour between nodes i and i + 1 (same contour): a_i = b_i = b_{i+1} = 0, which
  /// leaves no term of eq. 8 or eq. 10 coupling the two sides (see docs/snakes.md on why the paper's
  /// "a_i = b_i = 0" also needs b_{i+1}). False (nothing changed) if i is not a node with a spring.
  bool break_after(Index i);
  /// Nodes of contour k as a 2 x size block.
  Matrix2X contour_nodes(Index k) const;

  /// False (with the reason in *why) if the arrays disagree in size, the contours do not tile the
  /// nodes, a closed contour has fewer than 3 nodes, or a value is negative or not finite (anchors
  /// only where their stiffness is not zero).
  bool is_valid(std::string* why) const;
};

/// The dynamics evolve_snake() integrates.
enum class SnakeModel {
  /// T&W90 eq. 8-13: tension only in compression, evaluated explicitly (right-hand side); rigidity
  /// implicit; matrix (gamma/dt) I + B symmetric positive definite, factored by sparse LDL^T:
  ///   (gamma/dt) x^{t+dt} + B x^{t+dt} = (gamma/dt) x^t + alpha(x^t) - p grad P(x^t) + f^u.
  terzopoulos_waters,
  /// Kass, Witkin & Terzopoulos 1988 as scikit-image's active_contour (0.19) implements it: tension
  /// (always on) and rigidity both implicit, open ends handled by skimage's replaced matrix rows and
  /// doubled (free) or zeroed (fixed) end forces; matrix not symmetric, factored by sparse LU.
  kass_witkin_terzopoulos,
};

struct SnakeOptions {
  SnakeModel model = SnakeModel::terzopoulos_waters;
  Real gamma_over_dt = 0.5;  // gamma / dt of eq. 13 (paper: 0.5); skimage's `gamma`
  /// Image force strength p of eq. 12 (paper: 0.001). The force is f_i = -p grad P(x_i) + f^u_i,
  /// downhill in P, i.e. towards edges (docs/snakes.md discusses the sign printed in eq. 12).
  Real p = 0.001;
  int max_iterations = 2000;
  /// Converged when the largest node displacement of one step (pixels) is below this; with
  /// convergence_history > 0 see there. 0 never converges early (runs max_iterations).
  Real tolerance = 1e-3;
  /// 0: test the last step's motion. h > 0: skimage's test; every (h+1)-th step, converged when for
  /// one of the h previous iterates the largest per-node |dx| + |dy| to it is below tolerance.
  int convergence_history = 0;
  /// > 0: each displacement component dx of a step becomes max_step * tanh(dx / max_step), a soft
  /// cap that is skimage's max_px_move * tanh(dx) for max_step = 1. 0: uncapped (the paper).
  Real max_step = 0.0;

  bool is_valid(std::string* why) const;
};

/// What evolve_snake() did.
struct SnakeSummary {
  Status status;               // not ok: invalid options or set, or an empty potential
  int iterations = 0;          // time steps taken
  Real final_max_motion = 0;   // largest node displacement of the last step (pixels)
  bool converged = false;
  int factorizations = 0;      // matrix factorisations done by this call (0 when reused)
};

/// Integrates the contours of *set on the potential until converged or options.max_iterations
/// steps (T&W90 eq. 13, or the KWT scheme). Node positions are updated in place.
SnakeSummary evolve_snake(const Potential& potential, const SnakeOptions& options, SnakeSet* set);

/// Tension forces alpha_i of eq. 8 with a_i of eq. 9 (compression only) for the current positions;
/// *alpha is resized to 2 x n_nodes. As printed, alpha_i is the force the springs exert on node i
/// (a compressed spring pushes its nodes apart), so eq. 13 adds it on the right-hand side; the
/// printed "- alpha" would make compressed springs collapse (docs/snakes.md).
void snake_tension_forces(const SnakeSet& set, Matrix2X* alpha);
/// Rigidity forces beta_i of eq. 10 (beta = B x) for positions `x` (2 x n_nodes) of `set`'s layout;
/// *beta is resized to 2 x n_nodes. Free ends: curvature terms exist at interior nodes only.
void snake_rigidity_forces(const SnakeSet& set, const Matrix2X& x, Matrix2X* beta);

/// Points along the polyline `points` (2 x m) at equal arc-length steps of about `spacing` pixels
/// (T&W90 §6.5: "roughly 1 pixel apart"). Open: both end points kept. Closed: the segment from the
/// last point back to the first counts, and the first point is not repeated at the end.
Matrix2X resample_polyline(const Matrix2X& points, Real spacing, bool closed);

/// Exactly `count` points at equal arc-length steps along the polyline (open: both ends kept;
/// closed: the first point at the start, none repeated). count >= 2 (open) or >= 3 (closed).
Matrix2X resample_polyline_count(const Matrix2X& points, Index count, bool closed);

}  // namespace physface
