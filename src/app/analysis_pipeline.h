#pragma once
// Facial analysis of a frame sequence (T&W90 §6) without its outputs: the model framed on the
// first frame, its feature response, snakes tracking each frame, and both estimators with their
// refinement. `physface analyze` writes panels, tables and the summary from it; the Python API's
// physface.analyze() returns its estimates. Errors are UsageError with the command's messages.
#include <functional>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "app/analysis_io.h"
#include "app/analysis_model.h"
#include "app/face_init.h"
#include "physface/analysis/contraction_estimator.h"
#include "physface/analysis/feature_tracker.h"
#include "physface/analysis/landmarks.h"

namespace physface {

struct AnalysisOptions {
  bool auto_init = false;                   // contours from the model (synthetic input) or the face detector
  std::vector<FeatureContour> initial;      // the initial contours otherwise (validated by the caller)
  std::optional<CameraFile> camera;         // a synthetic sequence's camera; none: a frontal guess registered to frame 0
  std::string camera_source;                // where the camera came from, for messages
  std::string detector = "landmarks";       // footage with auto_init: landmarks | haar
  double prior_stiffness = 0.1;             // landmarks: spring from each snake node to the detector's outline (per px)
  double min_confidence = 0.5;              // frames below are flagged
  double sparsity = 0.04;                   // model estimator: L1 weight per contraction
  double coarse = 0;                        // snakes: first pass on a Gaussian potential of this width (px)
  double tolerance = kAnalyzeSnakeTolerance;
  int refine = 2;                           // settle-and-solve rounds per frame
  std::string response_cache;               // read if valid, else written; empty: none
};

struct FrameTiming {
  double landmarks = 0, potential = 0, snakes = 0, model = 0, rules = 0, refine = 0, render = 0;
};

struct FrameAnalysis {
  ContractionEstimate model, rules;         // rules: zeros when the rules do not apply (landmarks)
  FrameConfidence confidence;
  bool flagged = false;                     // confidence below min_confidence
  bool converged = true;                    // the snakes converged
  bool detector_missed = false;             // landmarks: the predictor ran in the last box
  int iterations = 0;                       // snake iterations
  std::vector<FeatureContour> contours;     // the tracked snakes
  FrameTiming timing;
};

class AnalysisPipeline {
 public:
  /// Frames the model on frame 0 (landmarks or the Haar detector for footage with auto_init; the
  /// camera of a synthetic sequence), builds or reads the feature response, and starts the tracker
  /// and the estimators. `log` gets the lines the command prints; `response_progress(done, total)`
  /// follows the response's settles. `world` and `makeup` must outlive the pipeline.
  AnalysisPipeline(const World& world, Makeup& makeup, const cv::Mat& frame0, const AnalysisOptions& options, std::ostream& log,
                   const std::function<void(int, int)>& response_progress = {});
  AnalysisPipeline(const AnalysisPipeline&) = delete;
  AnalysisPipeline& operator=(const AnalysisPipeline&) = delete;

  /// Tracks the next frame (the first call is frame 0, the calibration: its estimates are zero).
  FrameAnalysis next(const cv::Mat& frame);

  const std::vector<EstimatorParameter>& parameters() const { return params_; }
  const CameraFile& camera() const { return cam_; }
  bool known_camera() const { return known_camera_; }
  bool landmark_mode() const { return landmark_mode_; }
  bool rules_on() const { return !landmark_mode_; }
  const std::vector<FeatureContour>& initial_contours() const { return initial_; }
  const FeatureTracker& tracker() const { return tracker_; }
  const ModelEstimator& model_estimator() const { return *model_est_; }
  const RuleEstimator& rule_estimator() const { return *rule_est_; }
  const ModelRefiner& model_refiner() const { return *refine_model_; }
  int refinement_settles() const { return refine_model_->settles() + refine_rules_->settles(); }
  const EstimatorOptions& estimator_options() const { return eo_; }
  const LandmarkInit& landmark_init() const { return li_; }
  int detector_missed() const { return detector_missed_; }
  Real worst_prior_px() const { return worst_prior_px_; }
  double response_seconds() const { return response_seconds_; }
  bool response_cached() const { return cached_; }

 private:
  const World& world_;
  Makeup& makeup_;
  AnalysisOptions options_;
  int width_, height_;
  CameraFile cam_;
  bool known_camera_ = false, landmark_mode_ = false, cached_ = false;
  LandmarkDetector landmarker_;
  LandmarkInit li_;
  FaceLandmarks face_;
  std::vector<FeatureContour> initial_;
  ResponseSampling sampling_;
  FeatureResponse response_;
  std::vector<EstimatorParameter> params_;
  double response_seconds_ = 0;
  FeatureTracker tracker_;
  EstimatorOptions eo_;
  std::unique_ptr<ModelEstimator> model_est_;
  std::unique_ptr<RuleEstimator> rule_est_;
  std::unique_ptr<ModelRefiner> refine_model_, refine_rules_;
  std::size_t frame_ = 0;
  int detector_missed_ = 0;
  Real worst_prior_px_ = 0;
};

}  // namespace physface
