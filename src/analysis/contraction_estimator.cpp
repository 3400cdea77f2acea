// Contraction estimation from tracked contours: T&W90 §6.5's rules and a model-based bounded
// least-squares fit (see the header).
//
// Both compare the tracked contours with the model's projected outlines. Distances are measured
// from each model outline point to the tracked polyline along the tracked curve's normal (an
// ICP point-to-line residual), so how the snake nodes happen to be spaced along the feature does not
// matter; the residual at the relaxed first frame is stored and subtracted later (calibration), so
// a constant offset between image edge and model outline (shading, the snake's own bias) cancels.
#include "physface/analysis/contraction_estimator.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace physface {

namespace {
// the head's unknowns after the parameters: translation x, y (px), roll (rad), log of the zoom
constexpr Index kHeadParameters = 4;
}  // namespace

namespace {

constexpr Real kNaN = std::numeric_limits<Real>::quiet_NaN();
constexpr Real kPi = 3.14159265358979323846;

Eigen::Matrix2d rotation(Real a) {
  // on screen (y down) a positive angle turns counter-clockwise, as apply_head_pose
  Eigen::Matrix2d R;
  R << std::cos(a), std::sin(a), -std::sin(a), std::cos(a);
  return R;
}

Eigen::Matrix2d rotation_derivative(Real a) {
  Eigen::Matrix2d D;
  D << -std::sin(a), std::cos(a), -std::cos(a), -std::sin(a);
  return D;
}

const FeatureContour* find_tracked(const std::vector<FeatureContour>& cs, const std::string& name) {
  for (const FeatureContour& c : cs)
    if (c.name == name) return &c;
  return nullptr;
}

// an ICP similarity registration of every response outline onto the tracked contours
Similarity2 register_similarity(const FeatureResponse& r, const std::vector<FeatureContour>& tracked, Real max_distance) {
  Similarity2 sim;
  for (int it = 0; it < 30; ++it) {
    std::vector<Eigen::Vector2d> src, dst;
    for (const ResponseContour& rc : r.contours) {
      const FeatureContour* t = find_tracked(tracked, rc.name);
      if (!t) continue;
      for (Index j = 0; j < rc.rest.cols(); ++j) {
        const Eigen::Vector2d q = sim.apply(rc.rest.col(j));
        const CurveMatch m = closest_on_polyline(t->points, t->closed, q);
        if (!m.interior || m.distance > 4 * max_distance) continue;
        src.push_back(rc.rest.col(j));
        dst.push_back(m.point);
      }
    }
    if (src.size() < 3) break;
    Matrix2X from(2, src.size()), to(2, dst.size());
    for (std::size_t i = 0; i < src.size(); ++i) from.col(static_cast<Index>(i)) = src[i], to.col(static_cast<Index>(i)) = dst[i];
    if (!((from.colwise() - from.rowwise().mean()).squaredNorm() > 0)) break;  // all at one point
    const Similarity2 next = fit_similarity(from, to);
    const Real change = std::abs(next.scale - sim.scale) + std::abs(next.angle - sim.angle) + (next.t - sim.t).norm() * 1e-2;
    sim = next;
    if (change < 1e-9) break;
  }
  return sim;
}

}  // namespace

Similarity2 fit_similarity(const Matrix2X& from, const Matrix2X& to) {
  Similarity2 out;
  const Index n = from.cols();
  if (n < 2 || to.cols() != n) return out;
  // the least-squares similarity (Umeyama 1991, with scaling), Eigen's; dynamic-size copies, as
  // Eigen's fixed two-row path trips a GCC 12 -Wstringop-overread false positive
  const Eigen::MatrixXd src = from, dst = to;
  if (!((src.colwise() - src.rowwise().mean()).squaredNorm() > 0)) return out;
  const Eigen::MatrixXd T = Eigen::umeyama(src, dst, true);  // 3 x 3, homogeneous
  const Eigen::Matrix2d L = T.topLeftCorner(2, 2);
  const Real scale = std::sqrt(std::abs(L.determinant()));
  if (!(scale > 0) || !std::isfinite(scale)) return out;
  // R(angle) in Similarity2 is the standard mathematical rotation [c -s; s c]
  out.angle = std::atan2(L(1, 0), L(0, 0));
  out.scale = scale;
  out.t = T.topRightCorner(2, 1);
  return out;
}

namespace {

FeatureResponse registered(const FeatureResponse& r, const Similarity2& s) {
  FeatureResponse out = r;
  const Eigen::Matrix2d L = s.linear();
  for (ResponseContour& c : out.contours) {
    for (Index j = 0; j < c.rest.cols(); ++j) c.rest.col(j) = s.apply(c.rest.col(j));
    for (Matrix2X& m : c.linear) m = L * m;
    for (Matrix2X& m : c.quadratic) m = L * m;
  }
  for (CrossTerm& t : out.cross)
    for (Matrix2X& m : t.term) m = L * m;
  out.head_centre = s.apply(r.head_centre);
  return out;
}

// signed distances of the model outline at c (no head motion) to the tracked contour, per point
std::vector<Real> outline_offsets(const Matrix2X& outline, const FeatureContour& tracked, Real max_distance) {
  std::vector<Real> off(static_cast<std::size_t>(outline.cols()), kNaN);
  for (Index j = 0; j < outline.cols(); ++j) {
    const CurveMatch m = closest_on_polyline(tracked.points, tracked.closed, outline.col(j));
    if (!m.interior || m.distance > max_distance) continue;
    off[static_cast<std::size_t>(j)] = m.normal.dot(Eigen::Vector2d(outline.col(j)) - m.point);
  }
  return off;
}

// 1 / (1 + (turn / corner_deg)^2) per outline point, the turn measured over +-3 points
std::vector<Real> corner_weights(const Matrix2X& pts, bool closed, Real corner_deg) {
  const Index n = pts.cols();
  std::vector<Real> w(static_cast<std::size_t>(n), 1.0);
  if (corner_deg <= 0 || n < 5) return w;
  constexpr Index m = 3;
  for (Index j = 0; j < n; ++j) {
    Index a = j - m, b = j + m;
    if (closed) {
      a = (a + n) % n;
      b = b % n;
    } else if (a < 0 || b >= n) {
      continue;
    }
    const Eigen::Vector2d u = pts.col(j) - pts.col(a), v = pts.col(b) - pts.col(j);
    if (u.norm() < 1e-9 || v.norm() < 1e-9) continue;
    const Real turn = std::acos(std::clamp(u.dot(v) / (u.norm() * v.norm()), -1.0, 1.0)) * 180.0 / kPi;
    w[static_cast<std::size_t>(j)] = 1.0 / (1.0 + (turn / corner_deg) * (turn / corner_deg));
  }
  return w;
}

Real full_range_displacement(const ResponseContour& c, const std::vector<EstimatorParameter>& params, Index j) {
  Real worst = 0;
  for (std::size_t p = 0; p < params.size(); ++p) {
    const Real u = params[p].upper;
    worst = std::max(worst, (c.linear[p].col(j) * u + c.quadratic[p].col(j) * u * u).norm());
  }
  return worst;
}

}  // namespace

// ---------------------------------------------------------------- response model

Index FeatureResponse::find_param(const std::string& name) const {
  for (std::size_t p = 0; p < params.size(); ++p)
    if (params[p].name == name) return static_cast<Index>(p);
  return -1;
}

const ResponseContour* FeatureResponse::find_contour(const std::string& name) const {
  for (const ResponseContour& c : contours)
    if (c.name == name) return &c;
  return nullptr;
}

Matrix2X FeatureResponse::predict(std::size_t k, const std::vector<Real>& c) const {
  const ResponseContour& rc = contours[k];
  Matrix2X out = rc.rest;
  for (std::size_t p = 0; p < params.size() && p < c.size(); ++p) {
    const Real v = c[p];
    if (v == 0) continue;
    out += rc.linear[p] * v + rc.quadratic[p] * (v * v);
  }
  for (const CrossTerm& t : cross) {
    const Real w = c[static_cast<std::size_t>(t.p)] * c[static_cast<std::size_t>(t.q)];
    if (w != 0 && k < t.term.size()) out += t.term[k] * w;
  }
  return out;
}

Eigen::Vector2d FeatureResponse::derivative(std::size_t k, Index j, std::size_t p, const std::vector<Real>& c) const {
  const ResponseContour& rc = contours[k];
  Eigen::Vector2d d = rc.linear[p].col(j) + 2 * c[p] * rc.quadratic[p].col(j);
  for (const CrossTerm& t : cross) {
    if (k >= t.term.size()) continue;
    if (static_cast<std::size_t>(t.p) == p) d += t.term[k].col(j) * c[static_cast<std::size_t>(t.q)];
    else if (static_cast<std::size_t>(t.q) == p) d += t.term[k].col(j) * c[static_cast<std::size_t>(t.p)];
  }
  return d;
}

bool FeatureResponse::is_valid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (params.empty()) return fail("no parameters");
  if (contours.empty()) return fail("no contours");
  for (const EstimatorParameter& p : params)
    if (!(p.lower < p.upper) || !std::isfinite(p.lower) || !std::isfinite(p.upper))
      return fail("parameter " + p.name + ": bounds must be finite with lower < upper");
  for (const ResponseContour& c : contours) {
    if (c.rest.cols() < 2) return fail("contour " + c.name + ": fewer than 2 points");
    if (c.linear.size() != params.size() || c.quadratic.size() != params.size())
      return fail("contour " + c.name + ": one response per parameter expected");
    if (!c.rest.allFinite()) return fail("contour " + c.name + ": non-finite point");
    for (std::size_t p = 0; p < params.size(); ++p)
      if (c.linear[p].cols() != c.rest.cols() || c.quadratic[p].cols() != c.rest.cols() || !c.linear[p].allFinite() ||
          !c.quadratic[p].allFinite())
        return fail("contour " + c.name + ": response to " + params[p].name + " malformed");
  }
  for (const CrossTerm& t : cross) {
    if (t.p < 0 || t.q <= t.p || t.q >= static_cast<Index>(params.size())) return fail("cross term: bad parameter pair");
    if (t.term.size() != contours.size()) return fail("cross term: one block per contour expected");
    for (std::size_t k = 0; k < contours.size(); ++k)
      if (t.term[k].cols() != contours[k].rest.cols() || !t.term[k].allFinite()) return fail("cross term: malformed block");
  }
  return true;
}

void fit_quadratic_response(const Matrix2X& rest, const Matrix2X& at_c1, const Matrix2X& at_c2, Real c1, Real c2,
                            Matrix2X* linear, Matrix2X* quadratic) {
  const Matrix2X d1 = at_c1 - rest, d2 = at_c2 - rest;
  const Real det = c1 * c2 * (c2 - c1);
  *linear = (d1 * (c2 * c2) - d2 * (c1 * c1)) / det;
  *quadratic = (d2 * c1 - d1 * c2) / det;
}

// ---------------------------------------------------------------- geometry helpers

Eigen::Vector2d Similarity2::apply(const Eigen::Vector2d& p) const { return linear() * p + t; }

Matrix2X Similarity2::apply_to(const Matrix2X& points) const {
  Matrix2X out = linear() * points;
  out.colwise() += t;
  return out;
}

Eigen::Matrix2d Similarity2::linear() const {
  Eigen::Matrix2d R;
  R << std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle);
  return scale * R;
}

namespace {

CurveMatch closest_in_range(const Matrix2X& poly, bool closed, const Eigen::Vector2d& p, Index from, Index count) {
  CurveMatch best;
  best.distance = std::numeric_limits<Real>::infinity();
  const Index n = poly.cols();
  if (n < 2) return best;
  const Index segs = closed ? n : n - 1;
  for (Index s = 0; s < count; ++s) {
    Index i = from + s;
    if (closed) i = ((i % n) + n) % n;
    else if (i < 0 || i >= segs) continue;
    const Eigen::Vector2d a = poly.col(i), b = poly.col((i + 1) % n);
    const Eigen::Vector2d ab = b - a;
    const Real len2 = ab.squaredNorm();
    if (len2 <= 0) continue;
    const Real u = std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
    const Eigen::Vector2d q = a + u * ab;
    const Real d = (p - q).norm();
    if (d < best.distance) {
      best.distance = d;
      best.point = q;
      const Eigen::Vector2d tangent = ab / std::sqrt(len2);
      best.normal = Eigen::Vector2d(-tangent.y(), tangent.x());
      best.interior = closed || (!(i == 0 && u <= 0) && !(i == segs - 1 && u >= 1));
      best.segment = i;
    }
  }
  return best;
}

}  // namespace

CurveMatch closest_on_polyline(const Matrix2X& poly, bool closed, const Eigen::Vector2d& p) {
  const Index n = poly.cols();
  return closest_in_range(poly, closed, p, 0, closed ? n : n - 1);
}

CurveMatch closest_on_polyline(const Matrix2X& poly, bool closed, const Eigen::Vector2d& p, Index hint, Index window) {
  const Index n = poly.cols();
  const Index segs = closed ? n : n - 1;
  if (hint < 0 || hint >= segs || 2 * window + 1 >= segs) return closest_on_polyline(poly, closed, p);
  const CurveMatch m = closest_in_range(poly, closed, p, hint - window, 2 * window + 1);
  auto dist = [&](Index a, Index b) {
    const Index d = std::abs(a - b);
    return closed ? std::min(d, n - d) : d;
  };
  if (m.segment < 0 || dist(m.segment, hint) >= window) return closest_on_polyline(poly, closed, p);
  return m;
}

int bounded_least_squares(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const Eigen::VectorXd& lambda,
                          const Eigen::VectorXd& lower, const Eigen::VectorXd& upper, Eigen::VectorXd* xio,
                          const Eigen::VectorXd* mu) {
  const Index n = static_cast<Index>(A.cols());
  Eigen::MatrixXd H = A.transpose() * A;
  H.diagonal() += lambda;
  Eigen::VectorXd g0 = A.transpose() * b;
  if (mu) g0 -= *mu;
  Eigen::VectorXd& x = *xio;
  x = x.cwiseMax(lower).cwiseMin(upper);
  auto objective = [&](const Eigen::VectorXd& v) { return 0.5 * v.dot(H * v) - g0.dot(v); };
  const Real scale = std::max(H.diagonal().cwiseAbs().maxCoeff(), 1e-300);
  int it = 0;
  for (; it < 200; ++it) {
    const Eigen::VectorXd grad = H * x - g0;
    std::vector<Index> free;
    for (Index i = 0; i < n; ++i) {
      const bool at_lower = x[i] <= lower[i] + 1e-12 && grad[i] > 0;
      const bool at_upper = x[i] >= upper[i] - 1e-12 && grad[i] < 0;
      if (!at_lower && !at_upper) free.push_back(i);
    }
    if (free.empty()) break;
    Eigen::MatrixXd Hf(free.size(), free.size());
    Eigen::VectorXd gf(free.size());
    for (std::size_t r = 0; r < free.size(); ++r) {
      gf[static_cast<Index>(r)] = grad[free[r]];
      for (std::size_t c = 0; c < free.size(); ++c) Hf(static_cast<Index>(r), static_cast<Index>(c)) = H(free[r], free[c]);
    }
    const Eigen::VectorXd df = Hf.ldlt().solve(-gf);
    Eigen::VectorXd d = Eigen::VectorXd::Zero(n);
    for (std::size_t r = 0; r < free.size(); ++r) d[free[r]] = df[static_cast<Index>(r)];
    if (!d.allFinite()) break;
    // projected step with backtracking
    const Real f0 = objective(x);
    Real t = 1;
    Eigen::VectorXd xn = x;
    bool moved = false;
    for (int ls = 0; ls < 40; ++ls) {
      xn = (x + t * d).cwiseMax(lower).cwiseMin(upper);
      if (objective(xn) <= f0 + 1e-4 * grad.dot(xn - x)) {
        moved = true;
        break;
      }
      t *= 0.5;
    }
    if (!moved) break;
    const Real step = (xn - x).cwiseAbs().maxCoeff();
    x = xn;
    if (step * std::sqrt(scale) < 1e-12 * (1 + x.cwiseAbs().maxCoeff() * std::sqrt(scale))) break;
    if (step < 1e-12) break;
  }
  return it;
}

bool EstimatorOptions::is_valid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (gauss_newton_iterations < 1 || gauss_newton_iterations > 100) return fail("gauss_newton_iterations must lie in 1..100");
  if (!(ridge >= 0 && std::isfinite(ridge))) return fail("ridge must be >= 0");
  if (!(max_match_distance > 0)) return fail("max_match_distance must be > 0");
  if (!(stable_hairline_px > 0)) return fail("stable_hairline_px must be > 0");
  return true;
}

namespace {

// What both estimators do first on frame 0: check the response and the options, and register the
// model's outlines to the tracked contours when asked.
Status start_calibration(const EstimatorOptions& options, const std::vector<FeatureContour>& contours,
                         FeatureResponse* response, Similarity2* registration) {
  std::string why;
  if (!response->is_valid(&why)) return Status::error("model response: " + why);
  if (!options.is_valid(&why)) return Status::error("estimator options: " + why);
  if (options.register_first_frame && options.corresponding_points) {
    // the similarity of corresponding points (Umeyama), no closest-point search
    Index n = 0;
    for (const ResponseContour& rc : response->contours)
      if (const FeatureContour* t = find_tracked(contours, rc.name); t && t->points.cols() == rc.rest.cols()) n += rc.rest.cols();
    Matrix2X from(2, n), to(2, n);
    Index at = 0;
    for (const ResponseContour& rc : response->contours) {
      const FeatureContour* t = find_tracked(contours, rc.name);
      if (!t || t->points.cols() != rc.rest.cols()) continue;
      from.middleCols(at, rc.rest.cols()) = rc.rest;
      to.middleCols(at, rc.rest.cols()) = t->points;
      at += rc.rest.cols();
    }
    *registration = fit_similarity(from, to);
    *response = registered(*response, *registration);
  } else if (options.register_first_frame) {
    *registration = register_similarity(*response, contours, options.max_match_distance);
    *response = registered(*response, *registration);
  }
  return Status::success();
}

}  // namespace

// ---------------------------------------------------------------- model-based estimator

ModelEstimator::ModelEstimator(const FeatureResponse& response, const EstimatorOptions& options)
    : response_(response), options_(options) {
  x_ = Eigen::VectorXd::Zero(static_cast<Index>(response.params.size()) + kHeadParameters);
  // identifiability: the largest motion a parameter's full range gives any outline point
  for (std::size_t p = 0; p < response.params.size(); ++p) {
    const Real u = response.params[p].upper;
    Real peak = 0;
    for (const ResponseContour& c : response.contours)
      for (Index j = 0; j < c.rest.cols(); ++j)
        peak = std::max(peak, (c.linear[p].col(j) * u + c.quadratic[p].col(j) * u * u).norm());
    const Real threshold = options.min_visible * std::max(response.width, response.height);
    identifiable_.push_back(response.params[p].is_jaw || peak >= threshold);
  }
  free_ = identifiable_;
  for (const std::string& name : options.model_held)
    if (const Index p = response.find_param(name); p >= 0) free_[static_cast<std::size_t>(p)] = false;
  for (const EstimatorOptions::Tie& t : options.model_ties) {
    const Index f = response.find_param(t.follower), l = response.find_param(t.leader);
    if (f >= 0 && l >= 0 && f != l) ties_.push_back({f, {l, t.ratio}});
  }
}

std::vector<std::string> ModelEstimator::unidentifiable() const {
  std::vector<std::string> out;
  for (std::size_t p = 0; p < identifiable_.size(); ++p)
    if (!identifiable_[p]) out.push_back(response_.params[p].name);
  return out;
}

Status ModelEstimator::calibrate(const std::vector<FeatureContour>& contours) {
  if (Status s = start_calibration(options_, contours, &response_, &registration_); !s) return s;
  offset_.clear();
  weight_.clear();
  tracked_names_.clear();
  hint_.clear();
  for (const ResponseContour& rc : response_.contours) {
    weight_.push_back(corner_weights(rc.rest, rc.closed, options_.corner_deg));
    hint_.emplace_back(static_cast<std::size_t>(rc.rest.cols()), -1);
  }
  int used = 0;
  offset2_.clear();
  for (const ResponseContour& rc : response_.contours) {
    const FeatureContour* t = find_tracked(contours, rc.name);
    if (options_.corresponding_points) {
      if (t && t->points.cols() != rc.rest.cols())
        return Status::error("tracked contour '" + rc.name + "' has " + std::to_string(t->points.cols()) +
                             " points, the model's outline " + std::to_string(rc.rest.cols()) + " (corresponding points)");
      offset2_.push_back(t ? Matrix2X(rc.rest - t->points) : Matrix2X());
      offset_.emplace_back(static_cast<std::size_t>(rc.rest.cols()), t ? 0.0 : kNaN);
      if (t) used += 2 * static_cast<int>(rc.rest.cols());
      continue;
    }
    if (!t) {
      offset_.emplace_back(static_cast<std::size_t>(rc.rest.cols()), kNaN);
      continue;
    }
    offset_.push_back(outline_offsets(rc.rest, *t, options_.max_match_distance));
    for (Real o : offset_.back()) used += std::isfinite(o) ? 1 : 0;
  }
  if (used < static_cast<int>(response_.params.size()) + kHeadParameters)
    return Status::error("the tracked contours do not match the model's features (only " + std::to_string(used) +
                         " outline points within " + std::to_string(options_.max_match_distance) + " px)");
  x_.setZero();
  calibrated_ = true;
  return Status::success();
}

ContractionEstimate ModelEstimator::estimate(const std::vector<FeatureContour>& contours, const LocalModel* local) {
  ContractionEstimate out;
  const Index P = static_cast<Index>(response_.params.size());
  if (!calibrated_) {
    out.status = Status::error("model estimator: calibrate() on the first frame first");
    return out;
  }
  Eigen::VectorXd lower(P + kHeadParameters), upper(P + kHeadParameters);
  for (Index p = 0; p < P; ++p) {
    lower[p] = response_.params[static_cast<std::size_t>(p)].lower;
    upper[p] = response_.params[static_cast<std::size_t>(p)].upper;
  }
  for (Index k = P; k < P + kHeadParameters; ++k) {
    lower[k] = -std::numeric_limits<Real>::infinity();
    upper[k] = std::numeric_limits<Real>::infinity();
  }
  if (!options_.estimate_head_rotation) lower[P + 2] = upper[P + 2] = 0;
  if (!options_.estimate_head_scale) lower[P + 3] = upper[P + 3] = 0;
  std::vector<const FeatureContour*> tracked;
  for (const ResponseContour& rc : response_.contours) tracked.push_back(find_tracked(contours, rc.name));
  const Eigen::Vector2d centre = response_.head_centre;
  const bool local_ok = local && local->x_ref.size() == static_cast<std::size_t>(P) &&
                        local->base.size() == response_.contours.size() &&
                        local->jacobian.size() == static_cast<std::size_t>(P);
  Real rms = 0;
  // one Gauss-Newton pass from x_ (new closest points every iteration) with L1 weight `sparsity`
  // and the parameters outside `active` held at 0
  auto pass = [&](Real sparsity, const std::vector<bool>& active) -> Status {
    Eigen::VectorXd lo = lower, hi = upper;
    for (Index p = 0; p < P; ++p)
      if (!active[static_cast<std::size_t>(p)]) lo[p] = hi[p] = std::clamp(0.0, lower[p], upper[p]);
    // a tied follower is no free parameter: it takes its leader's value times the ratio
    auto follow = [&](Eigen::VectorXd& x) {
      for (const auto& [f, lr] : ties_) x[f] = std::clamp(lr.second * x[lr.first], lower[f], upper[f]);
    };
    x_ = x_.cwiseMax(lo).cwiseMin(hi);
    follow(x_);
    for (int it = 0; it < options_.gauss_newton_iterations; ++it) {
      std::vector<Real> c(static_cast<std::size_t>(P));
      for (Index p = 0; p < P; ++p) c[static_cast<std::size_t>(p)] = x_[p];
      const Eigen::Vector2d t(x_[P], x_[P + 1]);
      const Real roll = x_[P + 2];
      const Real zoom = std::exp(x_[P + 3]);
      const Eigen::Matrix2d R = rotation(roll), dR = rotation_derivative(roll);
      std::vector<Eigen::VectorXd> rows;
      std::vector<Real> res;
      for (std::size_t k = 0; k < response_.contours.size(); ++k) {
        if (!tracked[k]) continue;
        const ResponseContour& rc = response_.contours[k];
        // the outline and its derivatives at c: response table, or the local linearisation
        Matrix2X q0;
        std::vector<Matrix2X> dq(static_cast<std::size_t>(P));
        if (local_ok) {
          q0 = registration_.apply_to(local->base[k]);
          for (Index p = 0; p < P; ++p) {
            const std::size_t up = static_cast<std::size_t>(p);
            const bool fd = !local->jacobian[up].empty();
            if (fd) dq[up] = registration_.linear() * local->jacobian[up][k];
            else {
              dq[up].resize(2, rc.rest.cols());
              for (Index j = 0; j < rc.rest.cols(); ++j) dq[up].col(j) = response_.derivative(k, j, up, local->x_ref);
            }
            q0 += dq[up] * (c[up] - local->x_ref[up]);
          }
        } else {
          q0 = response_.predict(k, c);
          for (Index p = 0; p < P; ++p) {
            const std::size_t up = static_cast<std::size_t>(p);
            dq[up].resize(2, rc.rest.cols());
            for (Index j = 0; j < rc.rest.cols(); ++j) dq[up].col(j) = response_.derivative(k, j, up, c);
          }
        }
        // corners of the outline as predicted now (they sharpen and soften with the expression)
        const std::vector<Real> wk = corner_weights(q0, rc.closed, options_.corner_deg);
        if (options_.corresponding_points) {
          // both coordinates of each point against its counterpart, less the calibrated offset
          if (tracked[k]->points.cols() != rc.rest.cols())
            return Status::error("tracked contour '" + rc.name + "' changed its number of points");
          const Matrix2X& tp = tracked[k]->points;
          const Index m = tp.cols();
          for (Index j = 0; j < m; ++j) {
            const Eigen::Vector2d local = Eigen::Vector2d(q0.col(j)) - centre;
            const Eigen::Vector2d q = zoom * (R * local) + centre + t;
            const Eigen::Vector2d e = q - Eigen::Vector2d(tp.col(j)) - Eigen::Vector2d(offset2_[k].col(j));
            // the tracked curve's direction at the point: across it the full weight, along it
            // `tangential_weight` (landmarks jitter most along their contour)
            const Index ja = rc.closed ? (j + m - 1) % m : std::max<Index>(j - 1, 0);
            const Index jb = rc.closed ? (j + 1) % m : std::min<Index>(j + 1, m - 1);
            Eigen::Vector2d tangent = tp.col(jb) - tp.col(ja);
            if (tangent.norm() < 1e-9) tangent = Eigen::Vector2d(1, 0);
            tangent.normalize();
            const Eigen::Vector2d normal(-tangent.y(), tangent.x());
            const std::pair<Eigen::Vector2d, Real> dirs[2] = {{normal, 1.0}, {tangent, options_.tangential_weight}};
            for (const auto& [d, wd] : dirs) {
              if (wd <= 0) continue;
              Eigen::VectorXd row(P + kHeadParameters);
              for (Index p = 0; p < P; ++p) row[p] = zoom * d.dot(R * dq[static_cast<std::size_t>(p)].col(j));
              row[P] = d.x();
              row[P + 1] = d.y();
              row[P + 2] = zoom * d.dot(dR * local);
              row[P + 3] = zoom * d.dot(R * local);
              rows.push_back(wd * row);
              res.push_back(wd * d.dot(e));
            }
          }
          continue;
        }
        for (Index j = 0; j < rc.rest.cols(); ++j) {
          const Real off = offset_[k][static_cast<std::size_t>(j)];
          if (!std::isfinite(off)) continue;
          const Eigen::Vector2d local = Eigen::Vector2d(q0.col(j)) - centre;
          const Eigen::Vector2d q = zoom * (R * local) + centre + t;
          Index& hint = hint_[k][static_cast<std::size_t>(j)];
          const CurveMatch m = closest_on_polyline(tracked[k]->points, tracked[k]->closed, q, hint, 12);
          hint = m.segment;
          if (!m.interior || m.distance > options_.max_match_distance) continue;
          const Real r = m.normal.dot(q - m.point) - off;
          Eigen::VectorXd row(P + kHeadParameters);
          for (Index p = 0; p < P; ++p) row[p] = zoom * m.normal.dot(R * dq[static_cast<std::size_t>(p)].col(j));
          row[P] = m.normal.x();
          row[P + 1] = m.normal.y();
          row[P + 2] = zoom * m.normal.dot(dR * local);
          row[P + 3] = zoom * m.normal.dot(R * local);
          const Real wc = std::sqrt(std::min(wk[static_cast<std::size_t>(j)], weight_[k][static_cast<std::size_t>(j)]));
          rows.push_back(wc * row);
          res.push_back(wc * r);
        }
      }
      if (static_cast<Index>(rows.size()) < P + kHeadParameters)
        return Status::error("model estimator: only " + std::to_string(rows.size()) + " outline points matched");
      Eigen::MatrixXd A(rows.size(), P + kHeadParameters);
      Eigen::VectorXd b(rows.size());
      Real ss = 0;
      for (std::size_t i = 0; i < rows.size(); ++i) {
        // Huber weight (iteratively reweighted): large residuals count linearly, not quadratically
        const Real a = std::abs(res[i]);
        const Real wt = options_.huber_px > 0 && a > options_.huber_px ? std::sqrt(options_.huber_px / a) : 1.0;
        A.row(static_cast<Index>(i)) = wt * rows[i].transpose();
        b[static_cast<Index>(i)] = -wt * res[i];
        ss += res[i] * res[i];
      }
      rms = std::sqrt(ss / static_cast<Real>(rows.size()));
      // ties: the follower's column moves with its leader (chain rule), and drops out of the solve
      Eigen::VectorXd tlo = lo, thi = hi;
      for (const auto& [f, lr] : ties_) {
        A.col(lr.first) += lr.second * A.col(f);
        A.col(f).setZero();
        tlo[f] = thi[f] = x_[f];
      }
      // linearised about x_: minimise |A (x - x_) + r|^2 -> A x ~ A x_ - r
      b += A * x_;
      // ridge and L1 act on the normalised values u = c / range, relative to the mean curvature in u
      const Eigen::VectorXd diag = A.colwise().squaredNorm().transpose();
      Real mean_u = 0;
      for (Index p = 0; p < P; ++p) mean_u += diag[p] * (upper[p] - lower[p]) * (upper[p] - lower[p]);
      mean_u /= static_cast<Real>(P);
      Eigen::VectorXd lambda = Eigen::VectorXd::Zero(P + kHeadParameters), mu = Eigen::VectorXd::Zero(P + kHeadParameters);
      for (Index p = 0; p < P; ++p) {
        const Real range = upper[p] - lower[p];
        lambda[p] = options_.ridge * mean_u / (range * range);
        // L1 weight: the fraction `sparsity` of the range, plus a noise threshold (the lasso's
        // universal threshold): residual noise of rms px moves the gradient at 0 by about
        // rms * |column|, so a muscle whose evidence is below noise_threshold times that stays at 0
        if (!response_.params[static_cast<std::size_t>(p)].is_jaw && sparsity > 0)
          mu[p] = sparsity * range * diag[p] + options_.noise_threshold * rms * std::sqrt(diag[p]);
      }
      Eigen::VectorXd x = x_;
      out.iterations += bounded_least_squares(A, b, lambda, tlo, thi, &x, &mu);
      follow(x);
      const Real change = (x - x_).cwiseAbs().maxCoeff();
      x_ = x;
      if (change < 1e-6) break;
    }
    return Status::success();
  };
  // every identifiable parameter not held; the others stay at their lower bounds
  const std::vector<bool>& all = free_;
  auto solve = [&]() -> Status {
    if (Status s = pass(options_.sparsity, all); !s) return s;
    if (options_.sparsity > 0) {
      // relaxed lasso: the L1 pass picks the active muscles, a plain pass refits them without shrinkage
      std::vector<bool> active(static_cast<std::size_t>(P));
      for (Index p = 0; p < P; ++p)
        active[static_cast<std::size_t>(p)] =
            free_[static_cast<std::size_t>(p)] && (response_.params[static_cast<std::size_t>(p)].is_jaw || x_[p] > lower[p]);
      if (Status s = pass(0.0, active); !s) return s;
    }
    return Status::success();
  };
  const Eigen::VectorXd warm = x_;
  if (Status s = solve(); !s) {
    out.status = s;
    return out;
  }
  if (options_.restart_from_rest && warm.head(P).cwiseAbs().maxCoeff() > 0) {
    // the responses saturate (quadratic in c), so the fit is not convex: from the last frame's
    // estimate Gauss-Newton can stay in a local minimum while the face relaxes. A second start from
    // the relaxed face (the head pose kept) wins when it fits better.
    const Eigen::VectorXd first = x_;
    const Real first_rms = rms;
    x_ = warm;
    x_.head(P).setZero();
    for (Index p = 0; p < P; ++p) x_[p] = std::clamp(0.0, lower[p], upper[p]);
    if (Status s = solve(); !s || !(rms < first_rms)) {
      x_ = first;
      rms = first_rms;
    }
  }
  out.values.assign(static_cast<std::size_t>(P), 0);
  for (Index p = 0; p < P; ++p) out.values[static_cast<std::size_t>(p)] = x_[p];
  out.head.tx = x_[P];
  out.head.ty = x_[P + 1];
  out.head.roll_deg = x_[P + 2] * 180.0 / kPi;
  out.head.scale = std::exp(x_[P + 3]);
  out.rms_residual = rms;
  return out;
}

// ---------------------------------------------------------------- rule-based estimator (§6.5)

Eigen::Vector2d RuleEstimator::feature_point(const Matrix2X& contour, bool closed, Point which, Real midline_x) {
  const Matrix2X p = resample_polyline(contour, 0.5, closed);
  const Index n = p.cols();
  if (n == 0) return Eigen::Vector2d(kNaN, kNaN);
  if (which == Point::average) {
    if (closed && n >= 3) {
      // area centroid of the polygon: independent of how the nodes are spaced along it
      Real area = 0;
      Eigen::Vector2d c = Eigen::Vector2d::Zero();
      for (Index i = 0; i < n; ++i) {
        const Eigen::Vector2d a = p.col(i), b = p.col((i + 1) % n);
        const Real cr = a.x() * b.y() - b.x() * a.y();
        area += cr;
        c += cr * (a + b);
      }
      if (std::abs(area) > 1e-9) return c / (3 * area);
    }
    return p.rowwise().mean();
  }
  const bool left_side = p.row(0).mean() < midline_x;  // brow on the image's left (subject's right)
  Eigen::Vector2d dir;
  switch (which) {
    case Point::left_end: dir = {-1, 0}; break;
    case Point::right_end: dir = {1, 0}; break;
    case Point::top: dir = {0, -1}; break;
    case Point::inner:
    case Point::centre:
    case Point::outer: {
      // the upper side of the contour at a fraction of its width from the inner (medial) end
      const Real xa = p.row(0).minCoeff(), xb = p.row(0).maxCoeff();
      const Real f = which == Point::inner ? 0.15 : which == Point::centre ? 0.5 : 0.85;
      const Real xm = left_side ? xb - f * (xb - xa) : xa + f * (xb - xa);
      Real best = std::numeric_limits<Real>::infinity();
      Eigen::Vector2d hit(xm, kNaN);
      const Index segs = closed ? n : n - 1;
      for (Index i = 0; i < segs; ++i) {
        const Eigen::Vector2d a = p.col(i), b = p.col((i + 1) % n);
        if ((a.x() - xm) * (b.x() - xm) > 0 || a.x() == b.x()) continue;
        const Real u = (xm - a.x()) / (b.x() - a.x());
        const Real y = a.y() + u * (b.y() - a.y());
        if (y < best) {
          best = y;
          hit = Eigen::Vector2d(xm, y);
        }
      }
      return hit;
    }
    default: dir = {0, -1}; break;
  }
  // extreme along dir, averaged over the cap within 1 px of it (sub-pixel and robust to node wander)
  Real top = -std::numeric_limits<Real>::infinity();
  for (Index i = 0; i < n; ++i) top = std::max(top, dir.dot(Eigen::Vector2d(p.col(i))));
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  Real w = 0;
  for (Index i = 0; i < n; ++i) {
    const Real d = top - dir.dot(Eigen::Vector2d(p.col(i)));
    if (d > 1.0) continue;
    const Real wi = 1.0 - d;  // tent weight: continuous as points enter and leave the cap
    sum += wi * p.col(i);
    w += wi;
  }
  return sum / w;
}

RuleEstimator::RuleEstimator(const FeatureResponse& response, const EstimatorOptions& options)
    : response_(response), options_(options) {
  struct Spec {
    const char* param;
    const char* contour;
    Point point;
  };
  // T&W90 §6.5, items 1-3 (left/right are the subject's; the subject's right is the image's left)
  const Spec specs[] = {
      {"zygomatic_major_right", "lips", Point::left_end},     {"zygomatic_major_left", "lips", Point::right_end},
      {"inner_labi_nasi_right", "nasolabial_right", Point::top}, {"inner_labi_nasi_left", "nasolabial_left", Point::top},
      {"frontalis_inner_right", "brow_right", Point::inner},  {"frontalis_major_right", "brow_right", Point::centre},
      {"frontalis_outer_right", "brow_right", Point::outer},  {"frontalis_inner_left", "brow_left", Point::inner},
      {"frontalis_major_left", "brow_left", Point::centre},   {"frontalis_outer_left", "brow_left", Point::outer},
  };
  auto contour_index = [&](const std::string& name) -> Index {
    for (std::size_t k = 0; k < response_.contours.size(); ++k)
      if (response_.contours[k].name == name) return static_cast<Index>(k);
    return -1;
  };
  for (const Spec& s : specs) {
    const Index p = response_.find_param(s.param);
    const Index k = contour_index(s.contour);
    if (p < 0 || k < 0) continue;
    Rule r;
    r.contour = s.contour;
    r.point = s.point;
    r.param = p;
    r.k = static_cast<std::size_t>(k);
    rules_.push_back(r);
  }
  // groups: the muscles that share a contour are solved together from that contour's points
  for (std::size_t i = 0; i < rules_.size(); ++i) {
    Group* g = nullptr;
    for (Group& h : groups_)
      if (rules_[h.rules.front()].contour == rules_[i].contour) g = &h;
    if (!g) {
      groups_.emplace_back();
      g = &groups_.back();
    }
    g->rules.push_back(i);
    g->params.push_back(rules_[i].param);
  }
  jaw_ = response_.find_param("jaw_deg");
  const Index chin = contour_index("chin");
  if (jaw_ >= 0 && chin >= 0) {
    has_chin_ = true;
    chin_.contour = "chin";
    chin_.point = Point::average;
    chin_.param = jaw_;
    chin_.k = static_cast<std::size_t>(chin);
  }
  midline_x_ = response_.head_centre.x();
  for (const EstimatorOptions::Tie& t : options_.rule_ties) {
    const Index f = response_.find_param(t.follower), l = response_.find_param(t.leader);
    bool ruled = false;
    for (const Rule& r : rules_) ruled |= r.param == l;
    if (f >= 0 && l >= 0 && ruled && f != l) ties_.push_back({f, {l, t.ratio}});
  }
}

const std::vector<std::string>& RuleEstimator::paper_muscles() {
  static const std::vector<std::string> names = {
      "zygomatic_major_right", "zygomatic_major_left",  "inner_labi_nasi_right", "inner_labi_nasi_left",
      "frontalis_inner_right", "frontalis_major_right", "frontalis_outer_right", "frontalis_inner_left",
      "frontalis_major_left",  "frontalis_outer_left"};
  return names;
}

void RuleEstimator::apply_ties(std::vector<Real>* c) const {
  for (const auto& [f, lr] : ties_) {
    const EstimatorParameter& par = response_.params[static_cast<std::size_t>(f)];
    (*c)[static_cast<std::size_t>(f)] = std::clamp(lr.second * (*c)[static_cast<std::size_t>(lr.first)], par.lower, par.upper);
  }
}

std::vector<std::string> RuleEstimator::estimated() const {
  std::vector<std::string> out;
  for (const Rule& r : rules_) out.push_back(response_.params[static_cast<std::size_t>(r.param)].name);
  for (const auto& t : ties_) out.push_back(response_.params[static_cast<std::size_t>(t.first)].name);
  if (has_chin_) out.push_back(response_.params[static_cast<std::size_t>(jaw_)].name);
  return out;
}

std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> RuleEstimator::explain(const std::vector<Real>& c) const {
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> out;
  if (has_chin_) out.emplace_back(chin_.last, model_shift(chin_, c));
  for (const Rule& r : rules_) out.emplace_back(r.last, model_shift(r, c));
  return out;
}

Status RuleEstimator::make_patch(Rule* r, const std::vector<FeatureContour>& contours) const {
  const ResponseContour& rc = response_.contours[r->k];
  r->patch.clear();
  if (r->point == Point::average) {
    for (Index j = 0; j < rc.rest.cols(); ++j) r->patch.push_back(j);
  } else {
    const Eigen::Vector2d at = feature_point(rc.rest, rc.closed, r->point, midline_x_);
    for (Index j = 0; j < rc.rest.cols(); ++j)
      if ((Eigen::Vector2d(rc.rest.col(j)) - at).norm() <= options_.patch_px) r->patch.push_back(j);
  }
  if (r->patch.size() < 3) return Status::error("rules: the " + r->contour + " outline has no patch around its feature point");
  // the window: the patch's arc along the outline, widened by 12 points on either side
  {
    const Index K = rc.rest.cols();
    std::vector<Index> sorted = r->patch;
    std::sort(sorted.begin(), sorted.end());
    Index start = sorted.front(), end = sorted.back();
    if (rc.closed) {
      // the arc starts after the largest gap between consecutive patch points (cyclically)
      Index gap = sorted.front() + K - sorted.back(), at = 0;
      for (std::size_t i = 1; i < sorted.size(); ++i)
        if (sorted[i] - sorted[i - 1] > gap) {
          gap = sorted[i] - sorted[i - 1];
          at = static_cast<Index>(i);
        }
      start = sorted[static_cast<std::size_t>(at)];
      end = sorted[static_cast<std::size_t>((at + static_cast<Index>(sorted.size()) - 1) % static_cast<Index>(sorted.size()))];
      if (end < start) end += K;
    }
    constexpr Index kWiden = 12;
    r->window.clear();
    if (rc.closed && end - start + 2 * kWiden + 1 >= K) {
      for (Index j = 0; j < K; ++j) r->window.push_back(j);
    } else {
      for (Index j = start - kWiden; j <= end + kWiden; ++j) {
        if (rc.closed) r->window.push_back(((j % K) + K) % K);
        else if (j >= 0 && j < K) r->window.push_back(j);
      }
    }
    r->tracked_hint.assign(r->patch.size(), -1);
    r->patch_in_window.clear();
    for (Index j : r->patch)
      r->patch_in_window.push_back(static_cast<Index>(std::find(r->window.begin(), r->window.end(), j) - r->window.begin()));
  }
  const FeatureContour* t = find_tracked(contours, r->contour);
  if (!t) return Status::error("rules: no tracked contour '" + r->contour + "'");
  const std::vector<Real> all = outline_offsets(rc.rest, *t, options_.max_match_distance);
  r->offset.clear();
  for (Index j : r->patch) r->offset.push_back(all[static_cast<std::size_t>(j)]);
  r->point0 = feature_point(t->points, t->closed, r->point, midline_x_);
  // how well the patch pins each direction: along a straight stretch only the normal one
  Eigen::Matrix2d H = Eigen::Matrix2d::Zero();
  const Index K = rc.rest.cols();
  for (Index j : r->patch) {
    Index a = j - 1, b = j + 1;
    if (rc.closed) {
      a = (a + K) % K;
      b = b % K;
    } else {
      a = std::max<Index>(a, 0);
      b = std::min<Index>(b, K - 1);
    }
    const Eigen::Vector2d tg = (rc.rest.col(b) - rc.rest.col(a)).normalized();
    const Eigen::Vector2d nrm(-tg.y(), tg.x());
    H += nrm * nrm.transpose();
  }
  H /= static_cast<Real>(r->patch.size());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(H);
  r->whiten = eig.operatorSqrt();
  return Status::success();
}

Eigen::Vector2d RuleEstimator::patch_shift(const Rule& r, const Matrix2X& poly, bool closed,
                                           const std::vector<Real>* offsets, Eigen::Vector2d start,
                                           std::vector<Index>* hints) const {
  const ResponseContour& rc = response_.contours[r.k];
  Eigen::Vector2d d = start;
  for (int it = 0; it < 6; ++it) {
    Eigen::Matrix2d H = Eigen::Matrix2d::Zero();
    Eigen::Vector2d g = Eigen::Vector2d::Zero();
    for (std::size_t i = 0; i < r.patch.size(); ++i) {
      const Real off = offsets ? (*offsets)[i] : 0.0;
      if (!std::isfinite(off)) continue;
      const Eigen::Vector2d q = Eigen::Vector2d(rc.rest.col(r.patch[i])) + d;
      const CurveMatch m = hints ? closest_on_polyline(poly, closed, q, (*hints)[i], 6) : closest_on_polyline(poly, closed, q);
      if (hints) (*hints)[i] = m.segment;
      if (!m.interior || m.distance > options_.max_match_distance) continue;
      const Real res = m.normal.dot(q - m.point) - off;
      H += m.normal * m.normal.transpose();
      g += m.normal * res;
    }
    // a patch along a straight stretch leaves its tangent free: a small ridge keeps it at 0 there
    H.diagonal().array() += 1e-3 * (H.trace() + 1e-9);
    const Eigen::Vector2d step = -H.ldlt().solve(g);
    d += step;
    if (step.norm() < 1e-4) break;
  }
  return d;
}

Matrix2X RuleEstimator::predict(std::size_t k, const std::vector<Index>& ids, const std::vector<Real>& c) const {
  const ResponseContour& rc = response_.contours[k];
  const std::size_t P = response_.params.size();
  Matrix2X q(2, static_cast<Index>(ids.size()));
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const Index j = ids[i];
    Eigen::Vector2d v;
    if (!local_) {
      v = rc.rest.col(j);
      for (std::size_t p = 0; p < P; ++p)
        if (c[p] != 0) v += rc.linear[p].col(j) * c[p] + rc.quadratic[p].col(j) * (c[p] * c[p]);
      for (const CrossTerm& t : response_.cross)
        v += t.term[k].col(j) * (c[static_cast<std::size_t>(t.p)] * c[static_cast<std::size_t>(t.q)]);
    } else {
      v = registration_.apply(local_->base[k].col(j));
      for (std::size_t p = 0; p < P; ++p) {
        const Real d = c[p] - local_->x_ref[p];
        if (d == 0) continue;
        if (!local_->jacobian[p].empty()) v += registration_.linear() * local_->jacobian[p][k].col(j) * d;
        else v += response_.derivative(k, j, p, local_->x_ref) * d;
      }
    }
    q.col(static_cast<Index>(i)) = v;
  }
  return q;
}

Eigen::Vector2d RuleEstimator::model_shift(const Rule& r, const std::vector<Real>& c) const {
  // the predicted outline around the patch only; start from the patch points' mean displacement
  // (the model knows its correspondences)
  const Matrix2X pred = predict(r.k, r.window, c);
  Eigen::Vector2d start = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < r.patch.size(); ++i)
    start += pred.col(r.patch_in_window[i]) - response_.contours[r.k].rest.col(r.patch[i]);
  start /= static_cast<Real>(r.patch.size());
  const bool whole = r.window.size() == static_cast<std::size_t>(response_.contours[r.k].rest.cols());
  std::vector<Index> hints = r.patch_in_window;  // each patch point starts on its own segment
  return patch_shift(r, pred, whole && response_.contours[r.k].closed, nullptr, start, &hints);
}

Status RuleEstimator::calibrate(const std::vector<FeatureContour>& contours) {
  if (Status s = start_calibration(options_, contours, &response_, &registration_); !s) return s;
  midline_x_ = response_.head_centre.x();
  for (Rule& r : rules_) {
    if (Status s = make_patch(&r, contours); !s) return s;
    r.last.setZero();
  }
  if (has_chin_) {
    if (Status s = make_patch(&chin_, contours); !s) return s;
    chin_.last.setZero();
  }
  // the head frame: the hairline points that no muscle of the model moves
  hair_contour_ = -1;
  stable_hairline_.clear();
  last_values_.clear();
  for (std::size_t k = 0; k < response_.contours.size(); ++k)
    if (response_.contours[k].name == "hairline") hair_contour_ = static_cast<Index>(k);
  const FeatureContour* hair = find_tracked(contours, "hairline");
  if (hair_contour_ >= 0 && hair) {
    const ResponseContour& rc = response_.contours[static_cast<std::size_t>(hair_contour_)];
    hair_rest_ = rc.rest;
    hair_offset_ = outline_offsets(rc.rest, *hair, options_.max_match_distance);
    for (Index j = 0; j < rc.rest.cols(); ++j)
      if (std::isfinite(hair_offset_[static_cast<std::size_t>(j)]) &&
          full_range_displacement(rc, response_.params, j) < options_.stable_hairline_px)
        stable_hairline_.push_back(j);
  }
  head_ = HeadPose{};
  calibrated_ = true;
  return Status::success();
}

ContractionEstimate RuleEstimator::estimate(const std::vector<FeatureContour>& contours, const LocalModel* local) {
  ContractionEstimate out;
  const std::size_t P = response_.params.size();
  out.values.assign(P, 0);
  if (!calibrated_) {
    out.status = Status::error("rules: calibrate() on the first frame first");
    return out;
  }
  const bool local_ok = local && local->x_ref.size() == P && local->base.size() == response_.contours.size() &&
                        local->jacobian.size() == P;
  local_ = local_ok ? local : nullptr;
  struct Reset {
    const LocalModel** p;
    ~Reset() { *p = nullptr; }
  } reset{&local_};
  const Eigen::Vector2d centre = response_.head_centre;
  // 5. head reference frame: a rigid point-to-line fit of the stable hairline points, where the
  // model puts them for the contractions of the previous estimate (the last refinement round's, or
  // the previous frame's): "stable" points still move a few tenths of a pixel with the frontalis,
  // and taken as fixed they made the head follow the brows and the frontalis come out 20-35 % low
  const FeatureContour* hair = find_tracked(contours, "hairline");
  Eigen::Vector3d pose(head_.tx, head_.ty, head_.roll_deg * kPi / 180.0);
  Matrix2X hair_now = hair_rest_;
  if (hair && stable_hairline_.size() >= 3) {
    const std::vector<Real>& c_head = local_ ? local_->x_ref : last_values_;
    if (c_head.size() == P) {
      const Matrix2X q = predict(static_cast<std::size_t>(hair_contour_), stable_hairline_, c_head);
      for (std::size_t i = 0; i < stable_hairline_.size(); ++i) hair_now.col(stable_hairline_[i]) = q.col(static_cast<Index>(i));
    }
    for (int it = 0; it < 6; ++it) {
      const Eigen::Matrix2d R = rotation(pose[2]), dR = rotation_derivative(pose[2]);
      Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
      Eigen::Vector3d g = Eigen::Vector3d::Zero();
      int rows = 0;
      for (Index j : stable_hairline_) {
        const Eigen::Vector2d local = Eigen::Vector2d(hair_now.col(j)) - centre;
        const Eigen::Vector2d q = R * local + centre + pose.head<2>();
        const CurveMatch m = closest_on_polyline(hair->points, hair->closed, q);
        if (!m.interior || m.distance > options_.max_match_distance) continue;
        Eigen::Vector3d a(m.normal.x(), m.normal.y(), options_.estimate_head_rotation ? m.normal.dot(dR * local) : 0.0);
        const Real res = m.normal.dot(q - m.point) - hair_offset_[static_cast<std::size_t>(j)];
        H += a * a.transpose();
        g += a * res;
        ++rows;
      }
      if (rows < 3) break;
      H.diagonal().array() += 1e-9 * (1 + H.diagonal().maxCoeff());
      const Eigen::Vector3d d = -H.ldlt().solve(g);
      pose += d;
      if (d.cwiseAbs().maxCoeff() < 1e-7) break;
    }
  }
  head_.tx = pose[0];
  head_.ty = pose[1];
  head_.roll_deg = pose[2] * 180.0 / kPi;
  out.head = head_;
  // every tracked contour back into the calibration frame
  const Eigen::Matrix2d Rinv = rotation(-pose[2]);
  auto to_head = [&](const Matrix2X& pts) {
    Matrix2X q(2, pts.cols());
    for (Index i = 0; i < pts.cols(); ++i) q.col(i) = Rinv * (Eigen::Vector2d(pts.col(i)) - centre - pose.head<2>()) + centre;
    return q;
  };
  std::vector<Real> c(P, 0.0);
  if (local_) c = local_->x_ref;
  // small bounded Gauss-Newton: params `ids` so that the model's patch shifts match `meas`
  auto fit = [&](const std::vector<const Rule*>& rules, const std::vector<Eigen::Vector2d>& meas,
                 const std::vector<Index>& ids, Real* ss) {
    const Index m = static_cast<Index>(ids.size());
    Eigen::VectorXd x(m), lo(m), hi(m);
    for (Index i = 0; i < m; ++i) {
      const EstimatorParameter& par = response_.params[static_cast<std::size_t>(ids[static_cast<std::size_t>(i)])];
      lo[i] = par.lower;
      hi[i] = par.upper;
      x[i] = std::clamp(c[static_cast<std::size_t>(ids[static_cast<std::size_t>(i)])], par.lower, par.upper);
    }
    // rows[q] false: rule q does not depend on the parameter perturbed (its value is copied)
    auto residual = [&](const Eigen::VectorXd& v, const Eigen::VectorXd* base, const std::vector<char>* rows) {
      std::vector<Real> cc = c;
      for (Index i = 0; i < m; ++i) cc[static_cast<std::size_t>(ids[static_cast<std::size_t>(i)])] = v[i];
      apply_ties(&cc);
      Eigen::VectorXd r(2 * static_cast<Index>(rules.size()));
      for (std::size_t q = 0; q < rules.size(); ++q) {
        if (base && rows && !(*rows)[q]) {
          r.segment<2>(2 * static_cast<Index>(q)) = base->segment<2>(2 * static_cast<Index>(q));
          continue;
        }
        r.segment<2>(2 * static_cast<Index>(q)) = rules[q]->whiten * (model_shift(*rules[q], cc) - meas[q]);
      }
      return r;
    };
    Eigen::VectorXd r = residual(x, nullptr, nullptr);
    // which rules each parameter moves, from the first finite differences
    std::vector<std::vector<char>> depends(static_cast<std::size_t>(m), std::vector<char>(rules.size(), 1));
    for (int it = 0; it < 12; ++it) {
      Eigen::MatrixXd J(r.size(), m);
      for (Index i = 0; i < m; ++i) {
        Eigen::VectorXd xp = x;
        const Real h = 0.02 * (hi[i] - lo[i]);
        xp[i] = x[i] + h <= hi[i] ? x[i] + h : x[i] - h;
        std::vector<char>& dep = depends[static_cast<std::size_t>(i)];
        const Eigen::VectorXd rp = residual(xp, &r, it == 0 ? nullptr : &dep);
        J.col(i) = (rp - r) / (xp[i] - x[i]);
        if (it == 0)
          for (std::size_t q = 0; q < rules.size(); ++q)
            dep[q] = J.col(i).segment<2>(2 * static_cast<Index>(q)).cwiseAbs().maxCoeff() > 1e-9 ? 1 : 0;
      }
      Eigen::VectorXd xn = x;
      const Eigen::VectorXd bb = J * x - r;
      bounded_least_squares(J, bb, Eigen::VectorXd::Constant(m, 1e-9), lo, hi, &xn);
      const Real change = ((xn - x).array() / (hi - lo).array()).abs().maxCoeff();
      x = xn;
      r = residual(x, nullptr, nullptr);
      if (change < 1e-4) break;
    }
    for (Index i = 0; i < m; ++i) c[static_cast<std::size_t>(ids[static_cast<std::size_t>(i)])] = x[i];
    *ss += r.squaredNorm();
    return static_cast<int>(r.size());
  };
  Real ss = 0;
  int nres = 0;
  // every rule's point measured in the head frame: 4. the chin boss for the jaw, 1-3. the mouth
  // corners, nasolabial tops and brow points for their muscles; then all solved together, so that
  // each point's prediction includes the other estimated muscles (the jaw moves the mouth corners,
  // the zygomaticus lifts the chin a little)
  std::vector<const Rule*> rules;
  std::vector<Eigen::Vector2d> meas;
  std::vector<Index> ids;
  if (has_chin_) {
    const FeatureContour* chin = find_tracked(contours, "chin");
    if (chin) {
      const Matrix2X pts = to_head(chin->points);
      const Eigen::Vector2d start = feature_point(pts, chin->closed, Point::average, midline_x_) - chin_.point0;
      chin_.last = patch_shift(chin_, pts, chin->closed, &chin_.offset, start, &chin_.tracked_hint);
      rules.push_back(&chin_);
      meas.push_back(chin_.last);
      ids.push_back(jaw_);
    }
  }
  for (const Group& g : groups_) {
    const FeatureContour* t = find_tracked(contours, rules_[g.rules.front()].contour);
    if (!t) continue;
    const Matrix2X pts = to_head(t->points);
    for (std::size_t ri : g.rules) {
      const Eigen::Vector2d start = feature_point(pts, t->closed, rules_[ri].point, midline_x_) - rules_[ri].point0;
      rules_[ri].last = patch_shift(rules_[ri], pts, t->closed, &rules_[ri].offset,
                                    start.allFinite() ? start : rules_[ri].last, &rules_[ri].tracked_hint);
      rules.push_back(&rules_[ri]);
      meas.push_back(rules_[ri].last);
      ids.push_back(rules_[ri].param);
    }
  }
  if (!ids.empty()) nres += fit(rules, meas, ids, &ss);
  apply_ties(&c);
  out.values = c;
  last_values_ = c;
  out.rms_residual = nres ? std::sqrt(ss / nres) : 0;
  return out;
}

}  // namespace physface
