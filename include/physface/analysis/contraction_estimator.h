#pragma once
// Muscle contractions from tracked feature contours (T&W90 §6.5), two ways:
//
// - RuleEstimator: the paper's automatic procedure. Zygomaticus major L/R from the upper-lip
//   contour's end points (the mouth corners), levator labii superioris alaeque nasi L/R from the
//   uppermost points of the nasolabial contours, frontalis inner/major/outer L/R from the innermost,
//   centre and outermost brow points, jaw rotation from the average position of the chin boss, all
//   relative to a head frame from the hairline; the first (relaxed) frame calibrates. The lengths
//   are converted to contractions with the model's own response of the same points (calibration
//   against the model, as the paper calibrates rest lengths against the model's).
// - ModelEstimator (beyond the paper): every contraction, the jaw and the head pose at once by
//   bounded least squares, so that the model's projected feature outlines match the tracked
//   contours (point-to-curve distances), with the model's response to each muscle precomputed.
//
// Both work in image pixels on a FeatureResponse, which the app layer builds by settling the model
// (src/app/analysis_model.cpp); this module knows nothing of the renderer or the simulation.
#include <string>
#include <vector>

#include "physface/analysis/feature_tracker.h"
#include "physface/analysis/synthetic.h"

namespace physface {

/// One unknown: a muscle contraction (0..1) or the jaw angle (degrees).
struct EstimatorParameter {
  std::string name;   // muscle name, or "jaw_deg"
  Real lower = 0;
  Real upper = 1;
  bool is_jaw = false;
};

/// The model's projected outline of one feature and how it moves: point j of the outline is at
/// rest.col(j) + sum_p (linear[p].col(j) c_p + quadratic[p].col(j) c_p^2) (pixels; c_p in the
/// parameter's units). The quadratic term is fitted through two settled levels per parameter.
struct ResponseContour {
  std::string name;
  bool closed = true;
  Matrix2X rest;                     // (2 x K)
  std::vector<Matrix2X> linear;      // per parameter (2 x K)
  std::vector<Matrix2X> quadratic;   // per parameter (2 x K)
};

/// An interaction between two parameters p < q: the outlines move by term[k] c_p c_q more than the
/// sum of their separate responses (tissue nonlinearity where two muscles pull the same skin).
struct CrossTerm {
  Index p = -1, q = -1;
  std::vector<Matrix2X> term;  // per response contour (2 x K)
};

struct FeatureResponse {
  std::vector<EstimatorParameter> params;
  std::vector<ResponseContour> contours;
  std::vector<CrossTerm> cross;  // optional pairwise interactions
  int width = 0, height = 0;     // the image the outlines are projected into
  Eigen::Vector2d head_centre = Eigen::Vector2d::Zero();  // head rotation centre (pixels)

  Index find_param(const std::string& name) const;
  const ResponseContour* find_contour(const std::string& name) const;
  /// The predicted outline of contour k for parameter values c (size params).
  Matrix2X predict(std::size_t k, const std::vector<Real>& c) const;
  /// d predict(k, c) / d c_p at point j.
  Eigen::Vector2d derivative(std::size_t k, Index j, std::size_t p, const std::vector<Real>& c) const;
  /// False (with the reason) if sizes disagree or a value is not finite.
  bool is_valid(std::string* why) const;
};

/// Builds a ResponseContour's linear and quadratic terms from the outline at rest and at two
/// levels c1 < c2 of one parameter: d(c) = a c + b c^2 through d(c1) = d1, d(c2) = d2.
void fit_quadratic_response(const Matrix2X& rest, const Matrix2X& at_c1, const Matrix2X& at_c2, Real c1, Real c2,
                            Matrix2X* linear, Matrix2X* quadratic);

/// An estimate for one frame.
struct ContractionEstimate {
  std::vector<Real> values;       // per FeatureResponse::params
  HeadPose head;                  // head motion relative to the calibration frame
  Real rms_residual = 0;          // pixels (model estimator: point-to-curve; rules: fitted feature points)
  int iterations = 0;
  Status status;
};

/// Minimises |A x - b|^2 / 2 + sum_i lambda_i x_i^2 / 2 + sum_i mu_i x_i subject to
/// lower <= x <= upper (use +-infinity for unbounded components) by a projected Newton method with
/// an active set; x is the start and the result. `mu` (optional) is a linear term: with x >= 0 it is
/// an L1 penalty. A small dense problem (tens of unknowns). Returns the iterations used.
int bounded_least_squares(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const Eigen::VectorXd& lambda,
                          const Eigen::VectorXd& lower, const Eigen::VectorXd& upper, Eigen::VectorXd* x,
                          const Eigen::VectorXd* mu = nullptr);

/// Options of both estimators.
struct EstimatorOptions {
  int gauss_newton_iterations = 4;   // model estimator: outer iterations (new closest points each)
  Real ridge = 1e-6;                 // model estimator: lambda per parameter, relative to its range^2
                                     // and the mean diagonal of the normal matrix
  Real max_match_distance = 6.0;     // px: outline points farther than this from the tracked curve are dropped
  /// model estimator: Huber weights on the point-to-curve residuals beyond this many pixels
  /// (contour corners that the snake's rigidity rounds off); 0 = plain least squares
  Real huber_px = 0.3;
  /// model estimator: outline points where the model outline turns sharply (over +-3 px, at rest or
  /// as currently predicted) get the weight 1 / (1 + (turn / corner_deg)^2): the snake's rigidity
  /// cuts such corners (the mouth corners) by an amount that changes with the expression.
  /// 0 = equal weights.
  Real corner_deg = 30.0;
  /// model estimator: an L1 (sparsity) weight on every contraction, as a fraction of its range: a
  /// muscle whose evidence is below about this much stays at 0. 0 = none.
  Real sparsity = 0.0;
  /// model estimator, with sparsity > 0: the L1 weight also holds at 0 a muscle whose pull on the
  /// fit is below this many times the residual noise (rms px) along its response column, so that
  /// weakly visible muscles do not pick up image noise.
  Real noise_threshold = 3.0;
  /// model estimator: a parameter whose full range moves no outline point by this fraction of the
  /// image's larger side is not identifiable from the tracked contours (the lid muscles when no
  /// contour is on the lids): it is held at its lower bound and reported as such, never fitted to
  /// noise. 0.008 is 2 px at 256 x 256, where the default face's lid muscles move the brow contours
  /// 0.5-1.2 px and every other muscle some contour 2.7-16 px.
  Real min_visible = 0.008;
  bool estimate_head_rotation = true;
  /// Also a zoom of the head about its centre (the face nearer or farther from the camera): on for
  /// footage, off when the camera of a synthetic sequence is known exactly.
  bool estimate_head_scale = false;
  /// The tracked contours are given sampled at the response's points, point j of tracked contour k
  /// corresponding to point j of response contour k (landmark contours: the same landmarks on the
  /// frame and on the model). The fit then uses both coordinates of each point (point to point)
  /// instead of point-to-curve distances, and the first frame is registered by the similarity of
  /// the corresponding points. A thin outline (the outer lips at the mouth corners) no longer lets a
  /// point match the wrong side of the curve, nor hides motion along the curve.
  bool corresponding_points = false;
  /// Corresponding points: the weight of the residual along the tracked curve, relative to the one
  /// across it (1: plain point to point; 0: point to line through the corresponding point).
  Real tangential_weight = 0.25;
  /// Model estimator: besides the warm start from the previous frame, solve from the relaxed face
  /// and keep the better fit (the responses saturate, so the fit has local minima; on landmark
  /// contours a relaxing smile stayed at 0.5 from the warm start).
  bool restart_from_rest = false;
  /// Register the model's outlines to the first frame by a similarity transform (real footage,
  /// a different face or camera). Off when the camera of a synthetic sequence is known exactly.
  bool register_first_frame = false;
  /// Rules: hairline points whose model displacement stays below this (px, any parameter at its
  /// full range) define the head frame; the forehead top moves with the frontalis in the model.
  Real stable_hairline_px = 0.6;
  /// Rules: the contour within this distance (px) of a feature point measures its motion.
  Real patch_px = 4.0;
  /// Rules: muscles that follow a ruled muscle in a fixed ratio (follower = ratio x leader), for a
  /// face model that splits one of the paper's muscles into several actuators (the default face's
  /// medial frontalis strand follows the inner frontalis 0.6 : 1, as in FACS AU 1).
  struct Tie {
    std::string follower, leader;
    Real ratio = 1;
  };
  std::vector<Tie> rule_ties;
  /// Model estimator: muscles that the FACS table only ever contracts together in a fixed ratio
  /// (AU 1: the medial frontalis strand with the inner frontalis). The follower is not a free
  /// parameter but follows its leader, so two actuators that move the same skin the same way are
  /// not split at random between them.
  std::vector<Tie> model_ties;
  /// Model estimator: parameters held at their lower bounds, outside the estimator's vocabulary
  /// (the default analysis holds the muscles no expression of the FACS table uses)
  std::vector<std::string> model_held;
  bool is_valid(std::string* why) const;
};

/// A 2-D similarity p' = s R p + t (R a rotation by angle), used to register the model to frame 0.
struct Similarity2 {
  Real scale = 1, angle = 0;
  Eigen::Vector2d t = Eigen::Vector2d::Zero();
  Eigen::Vector2d apply(const Eigen::Vector2d& p) const;
  Matrix2X apply_to(const Matrix2X& points) const;
  Eigen::Matrix2d linear() const;
};

/// The least-squares similarity taking points `from` to corresponding points `to` (both 2 x n,
/// n >= 2; Umeyama's closed form). The identity when the points are degenerate.
Similarity2 fit_similarity(const Matrix2X& from, const Matrix2X& to);

/// Closest point of polyline `poly` (2 x m, closed or open) to p: the point, the unit normal there,
/// and whether it lies strictly inside a segment span (false at the open ends).
struct CurveMatch {
  Eigen::Vector2d point = Eigen::Vector2d::Zero();
  Eigen::Vector2d normal = Eigen::Vector2d::Zero();
  Real distance = 0;
  bool interior = false;
  Index segment = -1;  // the segment (from node `segment` to the next) the point lies on
};
CurveMatch closest_on_polyline(const Matrix2X& poly, bool closed, const Eigen::Vector2d& p);
/// The same, searching only the segments within `window` of `hint` (a previous match's segment)
/// and falling back to the whole polyline when the best lies at the window's edge or hint < 0.
CurveMatch closest_on_polyline(const Matrix2X& poly, bool closed, const Eigen::Vector2d& p, Index hint, Index window);

/// A linearisation of the model's outlines about x_ref, from the settled model itself (the app layer
/// settles the model at x_ref and, for the parameters in `jacobian`, at small steps from it):
///   outline_k(c) = base[k] + sum_p J_p,k (c_p - x_ref_p),
/// with J_p the finite difference jacobian[p] where given (non-empty) and the precomputed
/// response's derivative at x_ref otherwise. Model pixels, before any registration. Solving on it
/// and settling again is a Gauss-Newton iteration on the model itself, free of the response
/// table's superposition error (docs/analysis.md).
struct LocalModel {
  std::vector<Real> x_ref;                     // (params)
  std::vector<Matrix2X> base;                  // per response contour (2 x K): settled at x_ref
  std::vector<std::vector<Matrix2X>> jacobian; // per parameter: empty, or per contour (2 x K)
};

/// The model-based estimator (beyond the paper).
class ModelEstimator {
 public:
  ModelEstimator(const FeatureResponse& response, const EstimatorOptions& options);
  /// Frame 0 (relaxed): registers (optionally) and stores the point-to-curve offsets at rest.
  Status calibrate(const std::vector<FeatureContour>& contours);
  /// Later frames: the bounded least-squares fit, warm-started from the previous frame, on the
  /// precomputed response, or on `local` when given (see LocalModel).
  ContractionEstimate estimate(const std::vector<FeatureContour>& contours, const LocalModel* local = nullptr);
  /// The response as registered to the first frame.
  const FeatureResponse& response() const { return response_; }
  const Similarity2& registration() const { return registration_; }
  /// Per parameter: false when its full range moves no outline point by min_visible of the image.
  const std::vector<bool>& identifiable() const { return identifiable_; }
  /// Per parameter: identifiable and not held (options.model_held): the ones the fit moves.
  const std::vector<bool>& free() const { return free_; }
  /// The names of the parameters that are not identifiable (held at their lower bounds).
  std::vector<std::string> unidentifiable() const;

 private:
  FeatureResponse response_;  // registered copy
  std::vector<bool> identifiable_, free_;
  std::vector<std::pair<Index, std::pair<Index, Real>>> ties_;  // follower -> (leader, ratio)
  EstimatorOptions options_;
  std::vector<std::vector<Real>> offset_;  // per contour, per point: signed distance at calibration
  std::vector<Matrix2X> offset2_;          // corresponding points: per contour, the vector offsets at calibration
  std::vector<std::vector<Real>> weight_;  // per contour, per point: corner weight
  std::vector<std::vector<Index>> hint_;   // per contour, per point: the tracked segment matched last
  std::vector<Index> tracked_index_;       // per response contour: index in the tracked set (-1: absent)
  std::vector<std::string> tracked_names_;
  Eigen::VectorXd x_;                      // params then tx, ty, roll (rad)
  Similarity2 registration_;
  bool calibrated_ = false;
};

/// The paper's rule-based estimator (§6.5), calibrated against the model.
///
/// Each rule reads one feature point of one contour. A point's motion is measured as the
/// displacement of the contour around it (the model outline points within patch_px of the point,
/// fitted to the tracked contour by point-to-line distances), so that sliding snake nodes do not
/// move it; the model's prediction of the same point is measured the same way on the model's
/// predicted outline. The muscles that share a contour are solved together from their points (e.g.
/// inner, major and outer frontalis from the three brow points), bounded to their ranges, after the
/// head frame (hairline) and the jaw (chin boss), whose predicted effect on the other points is
/// taken into account. Muscles outside the paper's list stay at 0.
class RuleEstimator {
 public:
  RuleEstimator(const FeatureResponse& response, const EstimatorOptions& options);
  Status calibrate(const std::vector<FeatureContour>& contours);
  /// `local` (optional): the model settled at a previous estimate and linearised there, in place of
  /// the response table (as for the model estimator).
  ContractionEstimate estimate(const std::vector<FeatureContour>& contours, const LocalModel* local = nullptr);
  /// The parameters the rules estimate (others stay 0): names.
  std::vector<std::string> estimated() const;
  /// The muscles T&W90 §6.5 names, as the default face calls them (each needs its contour).
  static const std::vector<std::string>& paper_muscles();
  /// Per rule (chin first): the measured shift of its point in the last estimate() and the model's
  /// shift for parameters c (for diagnostics and tests).
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> explain(const std::vector<Real>& c) const;

  /// A named feature point of a contour (T&W90 §6.5's "endpoints", "uppermost", "innermost", ...):
  /// the extremes to the left, right and top, the brow's inner, centre and outer points (on its
  /// upper edge at 15, 50 and 85 % of its width from the inner end), and the average (the area
  /// centroid of a closed contour).
  enum class Point { left_end, right_end, top, inner, centre, outer, average };
  /// The point of a contour (2 x m). `midline_x` tells inner from outer for the brows.
  static Eigen::Vector2d feature_point(const Matrix2X& contour, bool closed, Point which, Real midline_x);

 private:
  struct Rule {
    std::string contour;
    Point point;
    Index param;                 // index in the response's params (-1: the jaw rule's own)
    std::size_t k = 0;           // response contour index
    std::vector<Index> patch;    // response points around the feature point
    std::vector<Index> window;   // the patch and its neighbours along the outline, in order
    std::vector<Index> patch_in_window;  // where each patch point sits in `window`
    std::vector<Index> tracked_hint;     // per patch point: the tracked segment matched last
    std::vector<Real> offset;    // their calibration offsets
    Eigen::Vector2d last = Eigen::Vector2d::Zero();  // the last measured shift
    Eigen::Vector2d point0 = Eigen::Vector2d::Zero();  // the tracked feature point at calibration
    Eigen::Matrix2d whiten = Eigen::Matrix2d::Identity();  // sqrt of the patch's normal information
  };
  struct Group {  // muscles solved together from their points (one brow, the mouth corners, ...)
    std::vector<std::size_t> rules;
    std::vector<Index> params;
  };
  Status make_patch(Rule* r, const std::vector<FeatureContour>& contours) const;
  /// Displacement of a rule's patch against a polyline (offsets subtracted), by 2-D point-to-line ICP.
  /// `hints` (optional, per patch point, in/out): the polyline segment each point matched last.
  Eigen::Vector2d patch_shift(const Rule& r, const Matrix2X& poly, bool closed, const std::vector<Real>* offsets,
                              Eigen::Vector2d start, std::vector<Index>* hints = nullptr) const;
  /// The model's displacement of a rule's patch for parameters c.
  Eigen::Vector2d model_shift(const Rule& r, const std::vector<Real>& c) const;
  /// The model's outline k for parameters c (the response table, or local_ when set), at the
  /// outline points `ids` only.
  Matrix2X predict(std::size_t k, const std::vector<Index>& ids, const std::vector<Real>& c) const;
  const LocalModel* local_ = nullptr;
  Similarity2 registration_;

  FeatureResponse response_;
  EstimatorOptions options_;
  std::vector<Rule> rules_;
  std::vector<Group> groups_;
  Rule chin_;
  bool has_chin_ = false;
  std::vector<std::pair<Index, std::pair<Index, Real>>> ties_;  // follower -> (leader, ratio)
  void apply_ties(std::vector<Real>* c) const;
  Index jaw_ = -1;
  Real midline_x_ = 0;
  std::vector<Index> stable_hairline_;    // model hairline points used for the head frame
  std::vector<Real> hair_offset_;
  Matrix2X hair_rest_;
  Index hair_contour_ = -1;
  HeadPose head_;
  std::vector<Real> last_values_;  // the previous frame's estimate (for the head frame)
  bool calibrated_ = false;
};

}  // namespace physface
