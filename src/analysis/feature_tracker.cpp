// Feature tracking, T&W90 §6.4: per frame one potential (two with the coarse pass), then the
// contours evolve from the previous frame's equilibrium until they settle.
#include "physface/analysis/feature_tracker.h"

#include <chrono>
#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include <opencv2/core.hpp>

namespace physface {

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string fmt(Real v) {
  std::ostringstream s;
  s.precision(4);
  s << v;
  return s.str();
}

}  // namespace

const std::vector<std::string>& feature_contour_names() {
  static const std::vector<std::string> names = {"hairline",         "brow_left", "brow_right", "nasolabial_left",
                                                 "nasolabial_right", "nose_tip",  "lips",       "chin"};
  return names;
}

Status validate_contours(const std::vector<FeatureContour>& contours, int width, int height) {
  if (contours.empty()) return Status::error("no contours");
  std::set<std::string> names;
  for (std::size_t k = 0; k < contours.size(); ++k) {
    const FeatureContour& c = contours[k];
    const std::string who = c.name.empty() ? "contour " + std::to_string(k) : "contour '" + c.name + "'";
    if (c.name.empty()) return Status::error(who + ": has no name");
    if (!names.insert(c.name).second) return Status::error(who + ": the name appears twice");
    if (c.points.cols() < 4)
      return Status::error(who + ": has " + std::to_string(c.points.cols()) + " points; at least 4 are needed");
    for (Index i = 0; i < c.points.cols(); ++i) {
      const Real x = c.points(0, i), y = c.points(1, i);
      if (!std::isfinite(x) || !std::isfinite(y)) return Status::error(who + ": point " + std::to_string(i) + " is not finite");
      if (x < 0 || y < 0 || x > width - 1 || y > height - 1)
        return Status::error(who + ": point " + std::to_string(i) + " (" + fmt(x) + ", " + fmt(y) + ") lies outside the " +
                             std::to_string(width) + "x" + std::to_string(height) + " image");
    }
  }
  return Status::success();
}

bool TrackerOptions::is_valid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  std::string w;
  if (!potential.is_valid(&w)) return fail("potential: " + w);
  if (!snake.is_valid(&w)) return fail("snake: " + w);
  if (!(node_spacing >= 0.25 && node_spacing <= 10)) return fail("node_spacing must lie in [0.25, 10] px");
  if (!(rest_length_factor > 0 && rest_length_factor <= 1)) return fail("rest_length_factor must lie in (0, 1]");
  if (!(coarse_sigma >= 0 && coarse_sigma <= 20)) return fail("coarse_sigma must lie in [0, 20] px");
  if (!(coarse_p >= 0 && std::isfinite(coarse_p))) return fail("coarse_p must be >= 0");
  if (coarse_iterations < 0) return fail("coarse_iterations must be >= 0");
  if (normal_check_every < 0 || normal_check_every > 1000) return fail("normal_check_every must lie in 0..1000");
  return true;
}

Status FeatureTracker::init(const std::vector<FeatureContour>& contours, int width, int height,
                            const TrackerOptions& options) {
  std::string why;
  if (!options.is_valid(&why)) return Status::error("tracker options: " + why);
  if (width < 8 || height < 8) return Status::error("frames of " + std::to_string(width) + "x" + std::to_string(height) +
                                                    " are too small to track");
  if (Status s = validate_contours(contours, width, height); !s) return s;
  options_ = options;
  width_ = width;
  height_ = height;
  frames_ = 0;
  set_ = SnakeSet{};
  names_.clear();
  for (const FeatureContour& c : contours) {
    Matrix2X nodes = resample_polyline(c.points, options.node_spacing, c.closed);
    if (nodes.cols() < 4) return Status::error("contour '" + c.name + "': shorter than 4 node spacings");
    set_.add_contour(nodes, c.closed);
    names_.push_back(c.name);
  }
  set_.rest_length *= options.rest_length_factor;
  previous_ = set_.x;
  return Status::success();
}

Status FeatureTracker::set_priors(const std::vector<FeatureContour>& priors, Real stiffness) {
  if (!(stiffness >= 0 && std::isfinite(stiffness))) return Status::error("prior stiffness must be finite and >= 0");
  if (names_.empty()) return Status::error("tracker: init() was not called");
  for (const FeatureContour& p : priors)
    if (p.points.cols() < 2 || !p.points.allFinite())
      return Status::error("prior '" + p.name + "' needs at least 2 finite points");
  set_.anchor_stiffness.setZero(set_.n_nodes());
  for (const FeatureContour& p : priors) {
    const auto it = std::find(names_.begin(), names_.end(), p.name);
    if (it == names_.end()) return Status::error("prior '" + p.name + "' names no tracked contour");
    const SnakeContour& c = set_.contours[static_cast<std::size_t>(it - names_.begin())];
    if (p.closed != c.closed) return Status::error("prior '" + p.name + "' is " + (p.closed ? "closed" : "open") + ", its contour is not");
    set_.anchor.middleCols(c.begin, c.size) = resample_polyline_count(p.points, c.size, c.closed);
    set_.anchor_stiffness.segment(c.begin, c.size).setConstant(stiffness);
  }
  return Status::success();
}

std::pair<Real, Real> FeatureTracker::prior_distance() const {
  Real ss = 0, worst = 0;
  Index n = 0;
  for (Index i = 0; i < set_.n_nodes(); ++i) {
    if (set_.anchor_stiffness[i] == 0) continue;
    const Real d = (set_.x.col(i) - set_.anchor.col(i)).norm();
    ss += d * d;
    worst = std::max(worst, d);
    ++n;
  }
  return {n > 0 ? std::sqrt(ss / static_cast<Real>(n)) : 0.0, worst};
}

TrackSummary FeatureTracker::track(const cv::Mat& frame) {
  TrackSummary out;
  if (names_.empty()) {
    out.status = Status::error("tracker: init() was not called");
    return out;
  }
  if (frame.cols != width_ || frame.rows != height_) {
    out.status = Status::error("frame " + std::to_string(frames_) + " is " + std::to_string(frame.cols) + "x" +
                               std::to_string(frame.rows) + ", the sequence started at " + std::to_string(width_) + "x" +
                               std::to_string(height_));
    return out;
  }
  auto t0 = std::chrono::steady_clock::now();
  if (Status s = compute_potential(frame, options_.potential, &fine_); !s) {
    out.status = s;
    return out;
  }
  if (options_.coarse_sigma > 0) {
    PotentialOptions po = options_.potential;
    po.smoothing = Smoothing::gaussian;
    po.sigma = options_.coarse_sigma;
    if (Status s = compute_potential(frame, po, &coarse_); !s) {
      out.status = s;
      return out;
    }
  }
  out.potential_seconds = seconds_since(t0);
  auto t1 = std::chrono::steady_clock::now();
  // start from the previous equilibrium, or from where it is heading
  const Matrix2X current = set_.x;
  if (options_.predict_motion && frames_ >= 2) set_.x = current + (current - previous_);
  previous_ = current;
  if (options_.coarse_sigma > 0 && options_.coarse_iterations > 0) {
    SnakeOptions so = options_.snake;
    so.p = options_.coarse_p;
    so.max_iterations = options_.coarse_iterations;
    const SnakeSummary s = evolve_snake(coarse_, so, &set_);
    if (!s.status) {
      out.status = s.status;
      return out;
    }
    out.iterations += s.iterations;
  }
  if (options_.normal_check_every <= 0) {
    const SnakeSummary s = evolve_snake(fine_, options_.snake, &set_);
    if (!s.status) {
      out.status = s.status;
      return out;
    }
    out.iterations += s.iterations;
    out.converged = s.converged;
    out.final_max_motion = s.final_max_motion;
  } else {
    // chunks of steps; converged when the motion across the contours per step is below tolerance
    SnakeOptions so = options_.snake;
    so.tolerance = 0;
    int done = 0;
    while (done < options_.snake.max_iterations) {
      so.max_iterations = std::min(options_.normal_check_every, options_.snake.max_iterations - done);
      const Matrix2X before = set_.x;
      const SnakeSummary s = evolve_snake(fine_, so, &set_);
      if (!s.status) {
        out.status = s.status;
        return out;
      }
      done += s.iterations;
      out.final_max_motion = s.final_max_motion;
      out.normal_motion = max_normal_motion(before) / std::max(s.iterations, 1);
      if (out.normal_motion < options_.snake.tolerance) {
        out.converged = true;
        break;
      }
    }
    out.iterations += done;
  }
  out.snake_seconds = seconds_since(t1);
  ++frames_;
  return out;
}

Real FeatureTracker::max_normal_motion(const Matrix2X& before) const {
  Real worst = 0;
  for (const SnakeContour& c : set_.contours) {
    for (Index k = 0; k < c.size; ++k) {
      const Index i = c.begin + k;
      Index a = k - 1, b = k + 1;
      if (c.closed) {
        a = (a + c.size) % c.size;
        b = b % c.size;
      } else {
        a = std::max<Index>(a, 0);
        b = std::min<Index>(b, c.size - 1);
      }
      Eigen::Vector2d t = set_.x.col(c.begin + b) - set_.x.col(c.begin + a);
      const Real len = t.norm();
      const Eigen::Vector2d d = set_.x.col(i) - before.col(i);
      if (len < 1e-12) {
        worst = std::max(worst, d.norm());
        continue;
      }
      t /= len;
      worst = std::max(worst, std::abs(d.x() * t.y() - d.y() * t.x()));
    }
  }
  return worst;
}

std::vector<FeatureContour> FeatureTracker::contours() const {
  std::vector<FeatureContour> out;
  for (std::size_t k = 0; k < names_.size(); ++k) {
    FeatureContour c;
    c.name = names_[k];
    c.closed = set_.contours[k].closed;
    c.points = set_.contour_nodes(static_cast<Index>(k));
    out.push_back(std::move(c));
  }
  return out;
}

FrameConfidence landmark_confidence(Real score, bool missed, Real prior_rms_px, Real interocular_px, bool converged) {
  FrameConfidence c;
  c.detector = missed ? 0.0 : std::clamp(score / 0.5, 0.0, 1.0);
  const Real scale = 0.03 * std::max(interocular_px, 1.0);
  c.agreement = std::exp(-(prior_rms_px / scale) * (prior_rms_px / scale));
  c.convergence = converged ? 1.0 : 0.7;
  c.value = c.detector * c.agreement * c.convergence;
  return c;
}

FrameConfidence makeup_confidence(Real fit_rms_px, bool converged) {
  FrameConfidence c;
  c.fit = std::exp(-fit_rms_px * fit_rms_px);
  c.convergence = converged ? 1.0 : 0.7;
  c.value = c.fit * c.convergence;
  return c;
}

}  // namespace physface
