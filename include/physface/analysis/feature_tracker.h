#pragma once
// Facial feature tracking with deformable contours (T&W90 §6.4): the contours along the hairline,
// eyebrows, nasolabial furrows, nose tip, lips and chin boss are evolved on each frame's potential
// until they settle, and the next frame starts from that equilibrium.
//
// All contours of a sequence live in one SnakeSet (separate blocks of one matrix, factored once).
// Coordinates are pixels with the potential's convention: x = column, y = row, pixel centres at
// integer coordinates.
#include <string>
#include <vector>

#include "physface/analysis/potential.h"
#include "physface/analysis/snake.h"

namespace cv {
class Mat;
}

namespace physface {

/// One named feature contour: a polyline the user drew (or the model's projected outline).
struct FeatureContour {
  std::string name;  // "hairline", "brow_left", "lips", ...
  bool closed = false;
  Matrix2X points;   // (2 x m) pixels
};

/// The contours of T&W90 §6.5 in the order the paper lists them (left/right = the subject's):
/// hairline, brow_left, brow_right, nasolabial_left, nasolabial_right, nose_tip, lips, chin.
/// The paper's separate upper and lower lip contours are one closed "lips" contour here (an open
/// contour's ends slide along the edge and do not follow the mouth corners; see docs/analysis.md).
const std::vector<std::string>& feature_contour_names();

/// Checks a contour set against a width x height frame: at least one contour, unique non-empty
/// names, at least 4 points each, every point finite and inside the image. The message names the
/// contour and the offending point.
Status validate_contours(const std::vector<FeatureContour>& contours, int width, int height);

struct TrackerOptions {
  PotentialOptions potential;  // the paper's filter (§6.5)
  SnakeOptions snake;          // the paper's parameters (gamma/dt 0.5, a 1.0, b 0.5, p 0.001)
  Real node_spacing = 1.0;     // pixels between nodes at initialisation (§6.5: "roughly 1 pixel")
  /// rest lengths = this factor x the initial node separations (§6.5: 1). Below 1 lets a feature
  /// that shrinks pull its contour in without the compression-only tension pushing back.
  Real rest_length_factor = 1.0;
  /// > 0: before the paper's potential, a first pass on a Gaussian-smoothed potential of this
  /// width (pixels), whose wider ravines capture features that moved further than the paper
  /// filter's ~2 px (e.g. the chin when the jaw opens). 0: the paper's single pass.
  Real coarse_sigma = 0.0;
  Real coarse_p = 0.004;       // image force strength of the coarse pass
  int coarse_iterations = 200; // at most this many steps of the coarse pass
  /// Start each frame from x_t + (x_t - x_{t-1}) (constant-velocity prediction) instead of x_t
  /// (beyond the paper: halves the steps per frame on smooth motion). false: from x_t (§6.4).
  bool predict_motion = true;
  /// > 0: the convergence test looks only at motion across the contours. The snakes are evolved in
  /// chunks of this many steps and stop when no node moved along its contour's normal by more than
  /// snake.tolerance per step over a chunk; nodes sliding along a feature (which no image force
  /// stops on a smooth edge, and which does not change the traced curve) no longer keep them going.
  /// 0: the snake's own test (largest node motion in any direction, every step).
  int normal_check_every = 10;

  bool is_valid(std::string* why) const;
};

/// What tracking one frame did.
struct TrackSummary {
  Status status;
  int iterations = 0;          // snake steps (both passes)
  Real normal_motion = 0;      // pixels per step across the contours in the last chunk (normal test)
  bool converged = false;      // the final pass met the snake tolerance
  Real final_max_motion = 0;   // pixels, last step
  double potential_seconds = 0;
  double snake_seconds = 0;
};

class FeatureTracker {
 public:
  /// Resamples the contours to node_spacing and builds the snake set; validates them against the
  /// frame size and the options.
  Status init(const std::vector<FeatureContour>& contours, int width, int height, const TrackerOptions& options);
  /// Holds the contours to prior outlines (a landmark detector's, for the next frame) by springs of
  /// `stiffness` (force per px of distance; the paper's tension is 1) from each node to the point at
  /// the node's arc-length fraction along its prior, as init() resampled the contour. Priors are
  /// matched by name, every one must name a tracked contour; contours without a prior stay free.
  /// Beyond the paper: on skin without make-up the image force alone lets contours creep.
  Status set_priors(const std::vector<FeatureContour>& priors, Real stiffness);
  /// RMS and largest distance (px) of the anchored nodes from their anchors now; 0 without priors.
  std::pair<Real, Real> prior_distance() const;
  /// Tracks one frame (8-bit grey or BGR, the size given to init()).
  TrackSummary track(const cv::Mat& frame);

  /// The current contours (snake nodes), in the order given to init().
  std::vector<FeatureContour> contours() const;
  const SnakeSet& snakes() const { return set_; }
  const Potential& potential() const { return fine_; }
  int frames() const { return frames_; }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  Real max_normal_motion(const Matrix2X& before) const;
  TrackerOptions options_;
  std::vector<std::string> names_;
  SnakeSet set_;
  Matrix2X previous_;  // nodes at the previous frame's equilibrium (for prediction)
  Potential fine_, coarse_;
  int width_ = 0, height_ = 0, frames_ = 0;
};

/// How far one frame's tracking can be trusted, 0..1 (docs/analysis.md, "Confidence"): the product
/// of its factors.
struct FrameConfidence {
  Real value = 1;
  Real detector = 1;     // landmarks: the detector's score (HOG margin) / 0.5, at most 1; 0 when it missed
  Real agreement = 1;    // landmarks: exp(-(d / (0.03 interocular))^2), d the RMS snake-to-landmark distance
  Real convergence = 1;  // 1, or 0.7 when the snakes did not settle
  Real fit = 1;          // make-up: exp(-(r / 1 px)^2), r the model fit's RMS residual
};
FrameConfidence landmark_confidence(Real detector_score, bool detector_missed, Real prior_rms_px, Real interocular_px,
                                    bool converged);
FrameConfidence makeup_confidence(Real fit_rms_px, bool converged);

}  // namespace physface
