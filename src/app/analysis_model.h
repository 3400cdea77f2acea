#pragma once
// The face model's side of the facial analysis (T&W90 §6.5): static equilibria, the make-up, the
// camera that projects feature outlines into the image, the painted renderer, and the model's
// precomputed feature response to each muscle. Needs the World and the renderer, so it lives in the
// app layer; the estimators themselves (physface/analysis/*) see only pixels.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "physface/analysis/contraction_estimator.h"
#include "physface/analysis/feature_tracker.h"
#include "physface/analysis/synthetic.h"
#include "physface/app/session.h"
#include "physface/render/camera.h"
#include "physface/render/renderer.h"

namespace cv {
class Mat;
}

namespace physface {

/// The snakes' convergence tolerance of `physface analyze` (px per step across the contours):
/// 1e-3 stopped drifting contours early enough to bias weak muscles under head motion.
constexpr Real kAnalyzeSnakeTolerance = 3e-4;

/// What a static settle did.
struct StaticSettleSummary {
  int iterations = 0;
  int evaluations = 0;     // force (and energy) evaluations
  Real max_force = 0;      // largest residual force on a mobile node at the end
  bool converged = false;
  double seconds = 0;
};

/// The static equilibrium of the model under `controls`, from the positions in *state (a warm
/// start: the previous frame of a sequence, or the rest state): applies the controls, then
/// minimises the potential energy (springs, volume, drives, gravity) over the mobile nodes by
/// L-BFGS with a diagonal (stiffness) preconditioner until the largest residual force is below
/// tol_force. The same equilibrium the damped dynamics settle to (docs/analysis.md: within 1e-4 cm
/// of a tightly converged RK2 settle on the surprise expression), about 20x faster, which lets
/// synthetic sequences and the response table settle every frame. Velocities are zeroed.
StaticSettleSummary settle_static(const World& world, const Controls& controls, SimState* state,
                                  Real tol_force = 1e-5, int max_iterations = 20000);

/// The camera and image of an analysis: the frontal view of the model (as FaceView frames it).
struct AnalysisView {
  Camera camera;
  int width = 256, height = 256;
};
AnalysisView default_analysis_view(const World& world, int width, int height);

/// Image coordinates (the potential's convention: pixel centres at integers) of world points (3 x n).
Matrix2X project_points(const AnalysisView& view, const Matrix3X& points);

/// The make-up of a World's face: regions, outlines and the painted surface. Fails unless the scene
/// is the default face (468-vertex MediaPipe mesh, no refinement).
struct Makeup {
  std::vector<MakeupRegion> regions;
  std::vector<RegionOutline> outlines;
  PaintedSurface painted;
};
Status make_makeup(const World& world, Makeup* out);

/// The projected outline of every painted region for a state (no head motion).
std::vector<FeatureContour> project_outlines(const World& world, const Makeup& makeup, const AnalysisView& view,
                                             const SimState& state);

/// Draws the face with or without make-up into 8-bit images; the GL context is created once.
class AnalysisRenderer {
 public:
  /// Throws UsageError when OSMesa cannot start.
  AnalysisRenderer(const World& world, const Makeup* makeup, const AnalysisView& view, int supersample = 2);
  /// Draws at `scale` x the view's size (1 or 2), painted or bare skin.
  Status draw(const SimState& state, const Controls& controls, bool painted, int scale, Image* out);

 private:
  const World& world_;
  const Makeup* makeup_;
  AnalysisView view_;
  std::unique_ptr<Renderer> renderer_;
  RenderOptions options_;
  FaceDecor decor_;
  bool has_decor_ = false;
  Matrix3X positions_, painted_positions_;
};

/// A synthetic frame at the view's size: rendered painted (or bare skin) at 2x, moved by the head pose (image
/// warp about `head_centre`), box-filtered down, converted to grey, then blurred and noised.
Status render_synthetic_frame(AnalysisRenderer& renderer, const AnalysisView& view, const SimState& state,
                              const Controls& controls, const HeadPose& pose, const Eigen::Vector2d& head_centre,
                              Real blur_sigma, Real noise_sigma, unsigned seed, cv::Mat* grey, bool painted = true);

/// The head rotation centre of a view: the projected centre of the face's bounds.
Eigen::Vector2d head_centre(const World& world, const AnalysisView& view);

/// Parameters the estimators solve for: every muscle of the rig (0..1) and the jaw (degrees).
std::vector<EstimatorParameter> estimator_parameters(const World& world);

/// How the response's outline points derive from the projected region outlines: per contour, per
/// point, the outline segment it lies on and its fraction along it (fixed at rest).
struct ResponseSampling {
  std::vector<std::vector<Index>> segment;
  std::vector<std::vector<Real>> fraction;
};

/// The sampling of the relaxed model's outlines at `spacing` px.
ResponseSampling response_sampling(const World& world, const Makeup& makeup, const AnalysisView& view,
                                   Real spacing = 1.0);

/// Points along polyline `points` at contour k's samples (the same segment and fraction as on the
/// model's outline): the counterparts of the response's points on a polyline through corresponding
/// vertices (landmark contours).
Matrix2X sample_polyline(const ResponseSampling& sampling, std::size_t k, const Matrix2X& points);
/// The response contours' points (one 2 x K block per contour) of the model in `state`.
std::vector<Matrix2X> sampled_outlines(const World& world, const Makeup& makeup, const AnalysisView& view,
                                       const ResponseSampling& sampling, const SimState& state);

/// The model's feature response (contraction_estimator.h): every parameter settled alone at two
/// levels (half and all of its range; the jaw at 8 and 16 degrees), projected, outlines sampled
/// as response_sampling() says. `progress(done, total)` is called after each settle.
Status build_feature_response(const World& world, const Makeup& makeup, const AnalysisView& view,
                              const ResponseSampling& sampling, FeatureResponse* out,
                              const std::function<void(int, int)>& progress = {});

/// Gauss-Newton on the model itself for the model-based estimator: settles the model at the
/// estimate, linearises it there (finite differences for the active parameters, refreshed only
/// when the estimate has moved; the response table's derivatives for the others) and solves again.
struct RefineOptions {
  int iterations = 2;         // settle-and-solve rounds per frame (0: the response table alone)
  bool finite_differences = false;  // finite-difference columns for the active parameters (else the table's)
  Real active = 0.03;         // parameters above this fraction of their range count as active
  Real step = 0.05;           // finite-difference step, fraction of the range (the jaw: 1 degree)
  Real refresh = 0.08;        // recompute the differences when a parameter moved this far (fraction of range)
  Real settle_tolerance = 1e-4;  // largest residual force of each settle (1e-5 moved no estimate by more than 0.005)
};

class ModelRefiner {
 public:
  ModelRefiner(const World& world, const Makeup& makeup, const AnalysisView& view, const ResponseSampling& sampling,
               const RefineOptions& options);
  /// Refines `estimate`: settles at it, linearises, and calls solve(local model) again, options.iterations times.
  ContractionEstimate refine(const std::function<ContractionEstimate(const LocalModel&)>& solve,
                             const ContractionEstimate& estimate);
  /// The model settled at the last refined estimate (for rendering), and its controls.
  const SimState& state() const { return state_; }
  Controls controls_of(const std::vector<Real>& values) const;
  int settles() const { return settles_; }

 private:
  const World& world_;
  const Makeup& makeup_;
  AnalysisView view_;
  const ResponseSampling& sampling_;
  RefineOptions options_;
  std::vector<EstimatorParameter> params_;
  SimState state_;
  std::vector<Real> x_jacobian_;                    // where the cached differences were taken
  std::vector<std::vector<Matrix2X>> jacobian_;     // per parameter (empty: not active)
  int settles_ = 0;
};

/// Pairs of parameters whose responses overlap (cosine of their displacement-magnitude fields over
/// the outline points above `min_overlap`), restricted to `among` when it is not empty.
std::vector<std::pair<Index, Index>> overlapping_pairs(const FeatureResponse& response, Real min_overlap,
                                                       const std::vector<Index>& among = {});

/// Adds (or replaces) the cross term of each pair: the model settled with both parameters at 60 %
/// of their range (the jaw at 10 degrees) against the sum of their separate responses.
Status add_cross_terms(const World& world, const Makeup& makeup, const AnalysisView& view,
                       const ResponseSampling& sampling, const std::vector<std::pair<Index, Index>>& pairs,
                       FeatureResponse* response, const std::function<void(int, int)>& progress = {});

/// Rule ties from the FACS table: a muscle the rules do not read follows a ruled muscle of the same
/// side that the same action unit drives, in the table's ratio.
std::vector<EstimatorOptions::Tie> default_rule_ties(const World& world);

/// Ties for the model estimator: muscles of one side that a single action unit contracts only ever
/// together, the weaker following the stronger in the ratio of their weights.
std::vector<EstimatorOptions::Tie> facs_model_ties(const World& world);

/// The muscles no expression of the FACS table contracts: the model estimator holds them at 0.
std::vector<std::string> muscles_outside_expressions(const World& world);

}  // namespace physface
