#include "app/analysis_pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <ostream>

namespace physface {

namespace {

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The landmark contours as the snakes refined them: each landmark moves with the snake at its
// arc-length fraction along the prior (the snake nodes are anchored at equal fractions of it).
std::vector<FeatureContour> refined_landmarks(const std::vector<FeatureContour>& priors, const std::vector<FeatureContour>& snakes) {
  std::vector<FeatureContour> out = priors;
  for (FeatureContour& c : out) {
    const auto it = std::find_if(snakes.begin(), snakes.end(), [&](const FeatureContour& s) { return s.name == c.name; });
    if (it == snakes.end()) continue;
    const Matrix2X& nodes = it->points;
    const Index m = c.points.cols(), n = nodes.cols();
    const Index segs = c.closed ? m : m - 1;
    std::vector<Real> cum(static_cast<std::size_t>(segs) + 1, 0.0);
    for (Index i = 0; i < segs; ++i) cum[i + 1] = cum[i] + (c.points.col((i + 1) % m) - c.points.col(i)).norm();
    if (!(cum.back() > 0) || n < 2) continue;
    for (Index v = 0; v < m; ++v) {
      const Real u = cum[v] / cum.back();                       // the vertex's fraction along the prior
      const Real at = u * static_cast<Real>(c.closed ? n : n - 1);  // ... in snake node steps
      const Index i0 = std::min<Index>(static_cast<Index>(std::floor(at)), c.closed ? n - 1 : n - 2);
      const Real f = at - static_cast<Real>(i0);
      c.points.col(v) = (1 - f) * nodes.col(i0) + f * nodes.col((i0 + 1) % n);
    }
  }
  return out;
}

}  // namespace

AnalysisPipeline::AnalysisPipeline(const World& world, Makeup& makeup, const cv::Mat& frame0, const AnalysisOptions& options,
                                   std::ostream& log, const std::function<void(int, int)>& response_progress)
    : world_(world), makeup_(makeup), options_(options), width_(frame0.cols), height_(frame0.rows) {
  const World& w = world_;
  Makeup& mk = makeup_;
  known_camera_ = options.camera.has_value();
  if (known_camera_) {
    cam_ = *options.camera;
    if (cam_.scene != w.scene.name)
      throw UsageError{options.camera_source + ": made for scene '" + cam_.scene + "', the analysis uses '" + w.scene.name + "'"};
  } else {
    cam_.view = default_analysis_view(w, width_, height_);
    cam_.head_centre = head_centre(w, cam_.view);
    cam_.scene = w.scene.name;
  }
  initial_ = options.initial;
  // footage with landmarks: dlib's detector finds the face, the model is framed on it, and the
  // tracked features are the landmark contours, on the frame and on the model alike
  landmark_mode_ = options.auto_init && !known_camera_ && options.detector == "landmarks";
  if (landmark_mode_) {
    if (Status s = landmarker_.load(find_landmark_model()); !s)
      throw UsageError{"--auto-init: " + s.message + "; or give --detector haar"};
    if (Status s = init_from_landmarks(w, landmarker_, frame0, &li_); !s) throw UsageError{s.message};
    cam_.view = li_.view;
    cam_.head_centre = head_centre(w, cam_.view);
    mk.outlines = li_.outlines;
    initial_ = contours_from_landmarks(li_.frame.points);
    if (Status s = validate_contours(initial_, width_, height_); !s)
      throw UsageError{"--auto-init: the face's landmarks leave the frame (" + s.message + "); give --contours FILE"};
    log << "face found at (" << li_.frame.box[0] << ", " << li_.frame.box[1] << ") " << li_.frame.box[2] << "x"
        << li_.frame.box[3] << " px in frame 0 (detector score " << std::fixed << std::setprecision(2) << li_.frame.score
        << "); model framed on it in " << li_.renders << " renderings, landmarks within " << li_.residual_px << " px RMS"
        << std::defaultfloat << "\n";
  }
  face_ = li_.frame;
  // outline samples 1 px apart on make-up edges; on landmark contours about half the landmarks'
  // spacing (interocular / 16): each landmark is one observation, and denser samples of the same
  // jittering point made its noise pass the estimator's noise threshold as a muscle (under rigid
  // motion of the astronaut photo: a false corrugator of 0.36 at 1 px, a mentalis of 0.17 at
  // interocular / 32)
  const Real sample_spacing = landmark_mode_ ? std::max(1.0, interocular_distance(li_.frame.points) / 16) : 1.0;
  sampling_ = response_sampling(w, mk, cam_.view, sample_spacing);
  if (options.auto_init && known_camera_) {
    // a synthetic sequence: the model's own outlines, projected by the sequence's camera
    const SimState rest = make_rest_state(w.model);
    initial_ = project_outlines(w, mk, cam_.view, rest);
    if (Status s = validate_contours(initial_, width_, height_); !s) throw UsageError{"--auto-init: " + s.message};
  } else if (options.auto_init && !landmark_mode_) {
    // footage: the Haar face detector places the model's outlines, the snakes refine them
    FaceDetection det;
    if (Status s = detect_initial_contours(w, mk, cam_.view, frame0, &initial_, &det); !s) throw UsageError{s.message};
    log << "face found at (" << det.face.x << ", " << det.face.y << ") " << det.face.width << "x" << det.face.height
        << " px in frame 0; feature template placed at scale " << std::fixed << std::setprecision(3)
        << std::hypot(det.affine(0, 0), det.affine(1, 0)) << " (box " << det.scale << ")"
        << (det.aligned ? ", aligned to the frame" : ", box only: the image alignment did not converge") << std::defaultfloat
        << "\n";
  }
  const auto t_resp = std::chrono::steady_clock::now();
  params_ = estimator_parameters(w);
  if (!options.response_cache.empty() && std::filesystem::exists(options.response_cache)) {
    Status s = read_response_cache(options.response_cache, cam_, outlines_key(mk.outlines), params_, &response_);
    if (s) cached_ = true;
    else log << "physface: " << s.message << "; computing it again\n";
  }
  if (!cached_) {
    if (Status s = build_feature_response(w, mk, cam_.view, sampling_, &response_, response_progress); !s)
      throw UsageError{s.message};
    if (!options.response_cache.empty())
      if (Status s = write_response_cache(options.response_cache, response_, cam_, outlines_key(mk.outlines)); !s)
        throw UsageError{s.message};
  }
  response_seconds_ = since(t_resp);
  // tracker and estimators
  TrackerOptions to;
  to.snake.tolerance = options.tolerance;
  to.coarse_sigma = options.coarse;
  if (Status s = tracker_.init(initial_, width_, height_, to); !s) throw UsageError{s.message};
  eo_.sparsity = options.sparsity;
  eo_.register_first_frame = !known_camera_;
  eo_.estimate_head_scale = landmark_mode_;
  eo_.corresponding_points = landmark_mode_;
  eo_.restart_from_rest = landmark_mode_;
  if (landmark_mode_) {
    // point to line through the corresponding point: dlib's landmarks jitter most along their
    // contours (a false mentalis of 0.25-0.38 under rigid motion with the along-curve residual)
    eo_.tangential_weight = 0;
    // the lasso's noise threshold assumes independent residuals; several samples share each
    // landmark's noise, so the threshold grows with the square root of the samples per landmark
    // (about 2 here: 3 -> 4.2; at 3 a false zygomaticus of 0.17 under rigid motion)
    std::size_t samples = 0, landmarks = 0;
    for (std::size_t c = 0; c < sampling_.segment.size(); ++c) samples += sampling_.segment[c].size();
    for (const LandmarkContour& d : landmark_contours()) landmarks += d.ids.size();
    eo_.noise_threshold *= std::sqrt(std::max<Real>(1.0, static_cast<Real>(samples) / static_cast<Real>(landmarks)));
    log << "landmark fit: " << samples << " outline samples on " << landmarks << " landmarks, noise threshold "
        << std::setprecision(3) << eo_.noise_threshold << std::defaultfloat << "\n";
    // landmark noise is about a pixel and an expression moves a landmark several: Huber weights at
    // 0.3 px (for point-to-curve residuals on make-up edges) made the smile's mouth corners outliers
    // and the zygomaticus was estimated 0 on the model's own bare-skin smile
    eo_.huber_px = 0;
  }
  eo_.rule_ties = default_rule_ties(w);
  eo_.model_ties = facs_model_ties(w);
  eo_.model_held = muscles_outside_expressions(w);
  model_est_ = std::make_unique<ModelEstimator>(response_, eo_);
  rule_est_ = std::make_unique<RuleEstimator>(response_, eo_);
  RefineOptions ro;
  ro.iterations = options.refine;
  refine_model_ = std::make_unique<ModelRefiner>(w, mk, cam_.view, sampling_, ro);
  refine_rules_ = std::make_unique<ModelRefiner>(w, mk, cam_.view, sampling_, ro);
}

FrameAnalysis AnalysisPipeline::next(const cv::Mat& frame) {
  const std::size_t k = frame_++;
  FrameAnalysis out;
  FrameTiming& tm = out.timing;
  // landmarks: this frame's detection (the face followed from the last), else the predictor in
  // the last box; the snakes are held to its contours
  const auto t_landmarks = std::chrono::steady_clock::now();
  if (landmark_mode_ && k > 0) {
    const Eigen::Vector4d last = face_.box;
    if (!landmarker_.detect(frame, &face_, &last)) {
      face_ = landmarker_.fit(frame, last);
      out.detector_missed = true;
      ++detector_missed_;
    }
  }
  if (landmark_mode_)
    if (Status s = tracker_.set_priors(contours_from_landmarks(face_.points), options_.prior_stiffness); !s)
      throw UsageError{"frame " + std::to_string(k) + ": " + s.message};
  tm.landmarks = since(t_landmarks);
  const TrackSummary ts = tracker_.track(frame);
  if (!ts.status) throw UsageError{"frame " + std::to_string(k) + ": " + ts.status.message};
  tm.potential = ts.potential_seconds;
  tm.snakes = ts.snake_seconds;
  out.iterations = ts.iterations;
  out.converged = ts.converged;
  out.contours = tracker_.contours();
  const std::vector<FeatureContour>& cs = out.contours;
  // landmarks: the estimator reads the snake-refined landmark contours at the response's samples
  std::vector<FeatureContour> fit_input = cs;
  if (landmark_mode_) {
    fit_input = refined_landmarks(contours_from_landmarks(face_.points), cs);
    for (std::size_t c = 0; c < fit_input.size(); ++c) fit_input[c].points = sample_polyline(sampling_, c, fit_input[c].points);
  }
  ContractionEstimate& em = out.model;
  ContractionEstimate& er = out.rules;
  if (k == 0) {
    if (Status s = model_est_->calibrate(fit_input); !s) throw UsageError{"frame 0: " + s.message};
    if (rules_on())
      if (Status s = rule_est_->calibrate(cs); !s) throw UsageError{"frame 0: " + s.message};
    em.values.assign(params_.size(), 0.0);
    er.values.assign(params_.size(), 0.0);
  } else {
    auto t0 = std::chrono::steady_clock::now();
    em = model_est_->estimate(fit_input);
    tm.model = since(t0);
    t0 = std::chrono::steady_clock::now();
    if (rules_on()) er = rule_est_->estimate(cs);
    else er.values.assign(params_.size(), 0.0);
    tm.rules = since(t0);
    if (!em.status) throw UsageError{"frame " + std::to_string(k) + ": " + em.status.message};
    if (!er.status) throw UsageError{"frame " + std::to_string(k) + ": " + er.status.message};
    t0 = std::chrono::steady_clock::now();
    if (options_.refine > 0) {
      em = refine_model_->refine([&](const LocalModel& lm) { return model_est_->estimate(fit_input, &lm); }, em);
      if (rules_on()) er = refine_rules_->refine([&](const LocalModel& lm) { return rule_est_->estimate(cs, &lm); }, er);
    }
    tm.refine = since(t0);
  }
  // tracking confidence (docs/analysis.md): convergence, and with landmarks the detector's
  // score and how closely the snakes keep to the landmark outlines
  out.confidence = landmark_mode_ ? landmark_confidence(face_.score, out.detector_missed, tracker_.prior_distance().first,
                                                        interocular_distance(face_.points), ts.converged)
                                  : makeup_confidence(em.rms_residual, ts.converged);
  if (landmark_mode_) worst_prior_px_ = std::max(worst_prior_px_, tracker_.prior_distance().second);
  out.flagged = out.confidence.value < options_.min_confidence;
  return out;
}

}  // namespace physface
