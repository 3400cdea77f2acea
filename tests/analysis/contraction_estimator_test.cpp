// The estimators' building blocks against closed-form answers, and both estimators on a small
// synthetic response whose truth is known exactly.
#include "physface/analysis/contraction_estimator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace physface {
namespace {

constexpr Real kInf = std::numeric_limits<Real>::infinity();

TEST(BoundedLeastSquares, UnboundedMatchesTheNormalEquations) {
  std::mt19937 rng(3);
  std::normal_distribution<Real> g(0, 1);
  Eigen::MatrixXd A(40, 5);
  Eigen::VectorXd b(40);
  for (Index i = 0; i < A.size(); ++i) A.data()[i] = g(rng);
  for (Index i = 0; i < b.size(); ++i) b[i] = g(rng);
  const Eigen::VectorXd lambda = Eigen::VectorXd::Constant(5, 0.1);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(5);
  bounded_least_squares(A, b, lambda, Eigen::VectorXd::Constant(5, -kInf), Eigen::VectorXd::Constant(5, kInf), &x);
  Eigen::MatrixXd H = A.transpose() * A;
  H.diagonal() += lambda;
  const Eigen::VectorXd expected = H.ldlt().solve(A.transpose() * b);
  EXPECT_LT((x - expected).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(BoundedLeastSquares, BoundedSolutionSatisfiesKkt) {
  std::mt19937 rng(5);
  std::normal_distribution<Real> g(0, 1);
  Eigen::MatrixXd A(30, 6);
  Eigen::VectorXd b(30);
  for (Index i = 0; i < A.size(); ++i) A.data()[i] = g(rng);
  for (Index i = 0; i < b.size(); ++i) b[i] = 3 * g(rng);
  const Eigen::VectorXd lo = Eigen::VectorXd::Zero(6), hi = Eigen::VectorXd::Constant(6, 0.5);
  Eigen::VectorXd x = Eigen::VectorXd::Constant(6, 0.25);
  bounded_least_squares(A, b, Eigen::VectorXd::Zero(6), lo, hi, &x);
  const Eigen::VectorXd grad = A.transpose() * (A * x - b);
  int bound = 0;
  for (Index i = 0; i < 6; ++i) {
    ASSERT_GE(x[i], lo[i]);
    ASSERT_LE(x[i], hi[i]);
    if (x[i] <= lo[i] + 1e-12) { EXPECT_GE(grad[i], -1e-8); ++bound; }
    else if (x[i] >= hi[i] - 1e-12) { EXPECT_LE(grad[i], 1e-8); ++bound; }
    else EXPECT_NEAR(grad[i], 0, 1e-8);
  }
  EXPECT_GT(bound, 0) << "the case should hit a bound";
}

TEST(BoundedLeastSquares, L1WeightZeroesWeakComponents) {
  // two decoupled unknowns, evidence 1.0 and 0.02: an L1 weight of 0.05 keeps the first, zeroes the
  // second, and shrinks the first by exactly mu / |a|^2
  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(2, 2);
  Eigen::VectorXd b(2);
  b << 1.0, 0.02;
  Eigen::VectorXd mu = Eigen::VectorXd::Constant(2, 0.05), x = Eigen::VectorXd::Zero(2);
  bounded_least_squares(A, b, Eigen::VectorXd::Zero(2), Eigen::VectorXd::Zero(2), Eigen::VectorXd::Constant(2, kInf), &x, &mu);
  EXPECT_NEAR(x[0], 0.95, 1e-12);
  EXPECT_EQ(x[1], 0.0);
}

TEST(QuadraticResponse, ReproducesAQuadraticExactly) {
  Matrix2X rest(2, 3), a(2, 3), bq(2, 3);
  rest << 0, 1, 2, 0, 0, 0;
  a << 1, -2, 0.5, 3, 0, 1;
  bq << -0.5, 1, 2, 0.25, 0, -1;
  auto at = [&](Real c) { return Matrix2X(rest + a * c + bq * c * c); };
  Matrix2X lin, quad;
  fit_quadratic_response(rest, at(0.5), at(1.0), 0.5, 1.0, &lin, &quad);
  EXPECT_LT((lin - a).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((quad - bq).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(FitSimilarity, RecoversAKnownSimilarityAndIsTheLeastSquaresClosedForm) {
  std::mt19937 rng(7);
  std::normal_distribution<Real> g(0.0, 1.0);
  Matrix2X from(2, 40);
  for (Index i = 0; i < from.cols(); ++i) from.col(i) = Eigen::Vector2d(3 * g(rng), 2 * g(rng));
  Similarity2 truth;
  truth.scale = 1.3, truth.angle = 0.4, truth.t = Eigen::Vector2d(2, -1);
  const Matrix2X exact = truth.apply_to(from);
  const Similarity2 fit = fit_similarity(from, exact);
  EXPECT_NEAR(fit.scale, 1.3, 1e-12);
  EXPECT_NEAR(fit.angle, 0.4, 1e-12);
  EXPECT_LT((fit.t - truth.t).norm(), 1e-12);
  // with noise: the least-squares closed form in 2-D (s, theta from the sums a = sum s.d and
  // b = sum s x d over the centred points; what the estimator computed by hand before Eigen's)
  Matrix2X noisy = exact;
  for (Index i = 0; i < noisy.cols(); ++i) noisy.col(i) += 0.2 * Eigen::Vector2d(g(rng), g(rng));
  const Eigen::Vector2d ms = from.rowwise().mean(), md = noisy.rowwise().mean();
  Real sxx = 0, a = 0, b = 0;
  for (Index i = 0; i < from.cols(); ++i) {
    const Eigen::Vector2d p = from.col(i) - ms, q = noisy.col(i) - md;
    sxx += p.squaredNorm(), a += p.dot(q), b += p.x() * q.y() - p.y() * q.x();
  }
  const Similarity2 ls = fit_similarity(from, noisy);
  EXPECT_NEAR(ls.angle, std::atan2(b, a), 1e-12);
  EXPECT_NEAR(ls.scale, std::hypot(a, b) / sxx, 1e-12);
  EXPECT_LT((ls.t - (md - ls.linear() * ms)).norm(), 1e-12);
  // a mirror image is not a similarity: the fit stays a rotation (no reflection)
  Matrix2X mirrored = exact;
  mirrored.row(0) *= -1;
  EXPECT_GT(fit_similarity(from, mirrored).linear().determinant(), 0.0);
  // degenerate input: the identity
  const Similarity2 none = fit_similarity(Matrix2X::Zero(2, 5), exact.leftCols(5));
  EXPECT_EQ(none.scale, 1.0);
  EXPECT_EQ(none.angle, 0.0);
}

TEST(Polyline, ClosestPointAndNormalOnASquare) {
  Matrix2X sq(2, 4);
  sq << 0, 10, 10, 0, 0, 0, 10, 10;
  const CurveMatch m = closest_on_polyline(sq, true, Eigen::Vector2d(4, -3));
  EXPECT_NEAR(m.distance, 3, 1e-12);
  EXPECT_NEAR(m.point.x(), 4, 1e-12);
  EXPECT_NEAR(m.point.y(), 0, 1e-12);
  EXPECT_NEAR(std::abs(m.normal.y()), 1, 1e-12);
  EXPECT_TRUE(m.interior);
  // open polyline: beyond its end the match is the end and not interior
  const CurveMatch e = closest_on_polyline(sq.leftCols(2), false, Eigen::Vector2d(13, 0));
  EXPECT_NEAR(e.distance, 3, 1e-12);
  EXPECT_FALSE(e.interior);
  // the windowed search finds the same point as the full one
  const CurveMatch w = closest_on_polyline(sq, true, Eigen::Vector2d(12, 6), 0, 1);
  EXPECT_NEAR(w.distance, 2, 1e-12);
}

TEST(RuleFeaturePoints, ExtremesAndCentroidOfARectangle) {
  // a closed 20 x 6 rectangle, centred at (50, 30)
  Matrix2X r(2, 4);
  r << 40, 60, 60, 40, 27, 27, 33, 33;
  using P = RuleEstimator::Point;
  const Eigen::Vector2d left = RuleEstimator::feature_point(r, true, P::left_end, 50);
  const Eigen::Vector2d right = RuleEstimator::feature_point(r, true, P::right_end, 50);
  const Eigen::Vector2d top = RuleEstimator::feature_point(r, true, P::top, 50);
  const Eigen::Vector2d avg = RuleEstimator::feature_point(r, true, P::average, 50);
  EXPECT_NEAR(left.x(), 40, 0.1);  // the extreme is averaged over the cap within 1 px of it
  EXPECT_NEAR(right.x(), 60, 0.1);
  EXPECT_NEAR(top.y(), 27, 0.1);
  EXPECT_NEAR(avg.x(), 50, 1e-9);
  EXPECT_NEAR(avg.y(), 30, 1e-9);
  // a brow on the image's right of the midline at x = 30: its inner end is its left end
  const Eigen::Vector2d inner = RuleEstimator::feature_point(r, true, P::inner, 30);
  const Eigen::Vector2d outer = RuleEstimator::feature_point(r, true, P::outer, 30);
  EXPECT_NEAR(inner.x(), 43, 1e-9);
  EXPECT_NEAR(outer.x(), 57, 1e-9);
  EXPECT_NEAR(inner.y(), 27, 1e-9);
}

// A toy face: a circle ("lips") that two "muscles" deform — one widens it sideways, one lifts its
// upper half — and a square ("brow") that a third lifts. Tracked contours are the predicted outlines at
// known values, moved by a known head translation and resampled with other node positions.
Matrix2X circle(Eigen::Vector2d c, Real r, int n, Real phase = 0) {
  Matrix2X p(2, n);
  for (int i = 0; i < n; ++i) {
    const Real a = 2 * 3.14159265358979323846 * (i + phase) / n;
    p.col(i) = c + r * Eigen::Vector2d(std::cos(a), std::sin(a));
  }
  return p;
}

FeatureResponse toy_response() {
  FeatureResponse fr;
  fr.params = {{"widen", 0, 1, false}, {"lift", 0, 1, false}, {"brow", 0, 1, false}};
  fr.width = fr.height = 128;
  fr.head_centre = {64, 64};
  ResponseContour lips{"lips", true, circle({64, 80}, 10, 120), {}, {}};
  ResponseContour brow{"brow", true, circle({64, 40}, 8, 100), {}, {}};
  for (ResponseContour* rc : {&lips, &brow}) {
    rc->linear.assign(3, Matrix2X::Zero(2, rc->rest.cols()));
    rc->quadratic.assign(3, Matrix2X::Zero(2, rc->rest.cols()));
  }
  for (Index j = 0; j < lips.rest.cols(); ++j) {
    const Eigen::Vector2d d = lips.rest.col(j) - Eigen::Vector2d(64, 80);
    lips.linear[0](0, j) = 0.4 * d.x();                  // widen: up to 40 % sideways
    lips.quadratic[0](0, j) = -0.1 * d.x();
    if (d.y() < 0) lips.linear[1](1, j) = 0.3 * d.y();   // lift: the upper half up
  }
  for (Index j = 0; j < brow.rest.cols(); ++j) {
    brow.linear[2](1, j) = -4.0;                          // brow: 4 px up
    brow.quadratic[2](1, j) = 1.0;
  }
  fr.contours = {lips, brow};
  return fr;
}

std::vector<FeatureContour> tracked(const FeatureResponse& fr, const std::vector<Real>& c, Eigen::Vector2d shift) {
  std::vector<FeatureContour> out;
  for (std::size_t k = 0; k < fr.contours.size(); ++k) {
    // predicted outline, densely resampled at other nodes than the response's (snake nodes slide)
    const Matrix2X q = fr.predict(k, c);
    const Index n = q.cols();
    Matrix2X p(2, 2 * n);
    for (Index i = 0; i < n; ++i) {
      p.col(2 * i) = q.col(i);
      p.col(2 * i + 1) = 0.5 * (q.col(i) + q.col((i + 1) % n));
    }
    out.push_back({fr.contours[k].name, true, p.colwise() + shift});
  }
  return out;
}

TEST(ModelEstimator, RecoversKnownContractionsAndHeadMotion) {
  const FeatureResponse fr = toy_response();
  std::string why;
  ASSERT_TRUE(fr.is_valid(&why)) << why;
  EstimatorOptions o;
  o.corner_deg = 0;
  ModelEstimator est(fr, o);
  ASSERT_TRUE(est.calibrate(tracked(fr, {0, 0, 0}, Eigen::Vector2d::Zero())).ok);
  for (const std::vector<Real>& truth : {std::vector<Real>{0.3, 0.0, 0.8}, {0.9, 0.5, 0.0}, {0.1, 0.7, 0.4}}) {
    const ContractionEstimate e = est.estimate(tracked(fr, truth, {2.5, -1.5}));
    ASSERT_TRUE(e.status.ok) << e.status.message;
    for (std::size_t p = 0; p < truth.size(); ++p) EXPECT_NEAR(e.values[p], truth[p], 0.01) << fr.params[p].name;
    EXPECT_NEAR(e.head.tx, 2.5, 0.05);
    EXPECT_NEAR(e.head.ty, -1.5, 0.05);
    EXPECT_LT(e.rms_residual, 0.1);
  }
}

TEST(ModelEstimator, HoldsAnInvisibleParameterAtZeroAndReportsIt) {
  // a fourth parameter that moves no outline point (a lid muscle seen by no contour)
  FeatureResponse fr = toy_response();
  fr.params.push_back({"lid", 0, 1, false});
  for (ResponseContour& rc : fr.contours) {
    rc.linear.push_back(Matrix2X::Zero(2, rc.rest.cols()));
    rc.quadratic.push_back(Matrix2X::Zero(2, rc.rest.cols()));
  }
  // and one that widens the brow by at most 0.5 px at full range, below 0.8 % of 128 px
  fr.params.push_back({"faint", 0, 1, false});
  for (ResponseContour& rc : fr.contours) {
    Matrix2X faint = Matrix2X::Zero(2, rc.rest.cols());
    if (rc.name == "brow")
      for (Index j = 0; j < rc.rest.cols(); ++j) faint(0, j) = (rc.rest(0, j) - 64.0) / 16.0;
    rc.linear.push_back(faint);
    rc.quadratic.push_back(Matrix2X::Zero(2, rc.rest.cols()));
  }
  EstimatorOptions o;
  o.corner_deg = 0;
  ModelEstimator est(fr, o);
  EXPECT_EQ(est.unidentifiable(), (std::vector<std::string>{"lid", "faint"}));
  ASSERT_TRUE(est.calibrate(tracked(fr, {0, 0, 0, 0, 0}, Eigen::Vector2d::Zero())).ok);
  // the faint one does move the frames: an estimator that fitted it would find 0.8
  const ContractionEstimate e = est.estimate(tracked(fr, {0.3, 0.2, 0.5, 0.0, 0.8}, Eigen::Vector2d::Zero()));
  ASSERT_TRUE(e.status.ok) << e.status.message;
  EXPECT_EQ(e.values[3], 0.0);
  EXPECT_EQ(e.values[4], 0.0);
  EXPECT_NEAR(e.values[2], 0.5, 0.02);
}

TEST(ModelEstimator, ATiedFollowerTakesItsLeadersValue) {
  // "lift" follows "widen" at half its value: the fit has one free parameter for both
  const FeatureResponse fr = toy_response();
  EstimatorOptions o;
  o.corner_deg = 0;
  o.model_ties = {{"lift", "widen", 0.5}};
  ModelEstimator est(fr, o);
  ASSERT_TRUE(est.calibrate(tracked(fr, {0, 0, 0}, Eigen::Vector2d::Zero())).ok);
  const ContractionEstimate e = est.estimate(tracked(fr, {0.6, 0.3, 0.2}, Eigen::Vector2d::Zero()));
  ASSERT_TRUE(e.status.ok) << e.status.message;
  EXPECT_NEAR(e.values[0], 0.6, 0.01);
  EXPECT_DOUBLE_EQ(e.values[1], 0.5 * e.values[0]);
  EXPECT_NEAR(e.values[2], 0.2, 0.01);
  // held muscles stay at 0 whatever the frames show
  o.model_ties.clear();
  o.model_held = {"brow"};
  ModelEstimator held(fr, o);
  ASSERT_TRUE(held.calibrate(tracked(fr, {0, 0, 0}, Eigen::Vector2d::Zero())).ok);
  const ContractionEstimate h = held.estimate(tracked(fr, {0.6, 0.3, 0.2}, Eigen::Vector2d::Zero()));
  ASSERT_TRUE(h.status.ok) << h.status.message;
  EXPECT_EQ(h.values[2], 0.0);
  EXPECT_FALSE(held.free()[2]);
  EXPECT_TRUE(held.identifiable()[2]);
}

TEST(ModelEstimator, SparsityHoldsAbsentMusclesAtZeroUnderNoise) {
  const FeatureResponse fr = toy_response();
  EstimatorOptions o;
  o.corner_deg = 0;
  o.sparsity = 0.04;
  ModelEstimator est(fr, o);
  ASSERT_TRUE(est.calibrate(tracked(fr, {0, 0, 0}, Eigen::Vector2d::Zero())).ok);
  // tracking error as snakes make it: smooth along the contour (rigidity), here up to about 0.4 px
  // along the normal in a few low harmonics
  std::mt19937 rng(11);
  std::normal_distribution<Real> g(0, 0.15);
  std::uniform_real_distribution<Real> phase(0, 6.283185307179586);
  std::vector<FeatureContour> cs = tracked(fr, {0.6, 0.0, 0.0}, Eigen::Vector2d::Zero());
  for (FeatureContour& c : cs) {
    const Eigen::Vector2d centre = c.points.rowwise().mean();
    Real amp[3], ph[3];
    for (int m = 0; m < 3; ++m) { amp[m] = g(rng); ph[m] = phase(rng); }
    for (Index i = 0; i < c.points.cols(); ++i) {
      const Eigen::Vector2d d = c.points.col(i) - centre;
      const Real theta = std::atan2(d.y(), d.x());
      Real delta = 0;
      for (int m = 0; m < 3; ++m) delta += amp[m] * std::cos((m + 1) * theta + ph[m]);
      c.points.col(i) += delta * d.normalized();
    }
  }
  const ContractionEstimate e = est.estimate(cs);
  ASSERT_TRUE(e.status.ok);
  EXPECT_NEAR(e.values[0], 0.6, 0.05);
  EXPECT_LT(e.values[1], 0.02);
  EXPECT_LT(e.values[2], 0.02);
}

TEST(ModelEstimator, EstimateBeforeCalibrationIsAnError) {
  ModelEstimator est(toy_response(), EstimatorOptions{});
  const ContractionEstimate e = est.estimate(tracked(toy_response(), {0, 0, 0}, Eigen::Vector2d::Zero()));
  EXPECT_FALSE(e.status.ok);
}

}  // namespace
}  // namespace physface
