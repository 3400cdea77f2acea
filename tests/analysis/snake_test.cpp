// Deformable contours (T&W90 eq. 8-13): settling on edges, breaks, compression-only tension,
// the semi-implicit step, one factorisation per contour set, fixed ends, errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/core.hpp>

#include "physface/analysis/potential.h"
#include "physface/analysis/snake.h"

namespace physface {
namespace {

constexpr Real kPi = 3.14159265358979323846;

// light background with dark horizontal bands [top, bottom) (rows); top edge at y = top - 1/2
cv::Mat bands_image(int width, int height, const std::vector<std::pair<int, int>>& bands) {
  cv::Mat img(height, width, CV_8UC1, cv::Scalar(200));
  for (const auto& [top, bottom] : bands) img.rowRange(top, bottom).setTo(60);
  return img;
}

// dark disc of radius r at (cx, cy): grey level = area coverage of a pixel-wide ramp across the rim
cv::Mat disc_image(int width, int height, Real cx, Real cy, Real r) {
  cv::Mat img(height, width, CV_8UC1);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const Real d = std::hypot(x - cx, y - cy);
      const Real inside = std::clamp(r - d + 0.5, 0.0, 1.0);
      img.at<unsigned char>(y, x) = static_cast<unsigned char>(std::lround(200.0 - 140.0 * inside));
    }
  return img;
}

Matrix2X line(Real x0, Real y0, Real x1, Real y1) {
  Matrix2X p(2, 2);
  p << x0, x1, y0, y1;
  return resample_polyline(p, 1.0, false);
}

Matrix2X circle(Real cx, Real cy, Real r, int n) {
  Matrix2X p(2, n);
  for (int k = 0; k < n; ++k) {
    const Real t = 2 * kPi * k / n;
    p.col(k) << cx + r * std::cos(t), cy + r * std::sin(t);
  }
  return p;
}

Potential paper_potential(const cv::Mat& img) {
  Status st;
  Potential p = compute_potential(img, PotentialOptions{}, &st);
  EXPECT_TRUE(st.ok) << st.message;
  return p;
}

TEST(Snake, OpenContourSettlesOnBandEdge) {
  const Potential pot = paper_potential(bands_image(200, 160, {{60, 100}}));
  SnakeSet set;
  set.add_contour(line(20, 61.5, 180, 61.5), false);  // 2 px inside the band
  const SnakeSummary s = evolve_snake(pot, SnakeOptions{}, &set);
  ASSERT_TRUE(s.status.ok) << s.status.message;
  EXPECT_TRUE(s.converged);
  EXPECT_LT(s.final_max_motion, SnakeOptions{}.tolerance);
  const Real worst = (set.x.row(1).array() - 59.5).abs().maxCoeff();
  EXPECT_LT(worst, 0.5);
  RecordProperty("band_edge_error_px", std::to_string(worst));
}

TEST(Snake, ClosedContourSettlesOnDiscEdge) {
  const Real cx = 100.3, cy = 80.6, radius = 30.0;
  const Potential pot = paper_potential(disc_image(200, 160, cx, cy, radius));
  SnakeSet set;
  set.add_contour(resample_polyline(circle(cx + 0.4, cy - 0.3, radius + 1.5, 64), 1.0, true), true);
  const SnakeSummary s = evolve_snake(pot, SnakeOptions{}, &set);
  ASSERT_TRUE(s.status.ok) << s.status.message;
  EXPECT_TRUE(s.converged);
  Real worst = 0;
  for (Index i = 0; i < set.n_nodes(); ++i)
    worst = std::max(worst, std::abs(std::hypot(set.x(0, i) - cx, set.x(1, i) - cy) - radius));
  EXPECT_LT(worst, 0.5);
}

TEST(Snake, ForceIsDownhillInP) {
  // f = -p grad P: a free node on the outer slope of a ravine moves towards the ravine bottom
  const Potential pot = paper_potential(bands_image(100, 100, {{50, 100}}));
  SnakeSet set;
  Matrix2X one(2, 1);
  one << 50.0, 48.0;  // above the edge at y = 49.5
  set.add_contour(one, false);
  SnakeOptions o;
  o.max_iterations = 1;
  evolve_snake(pot, o, &set);
  EXPECT_GT(set.x(1, 0), 48.0);
  EXPECT_LT(pot.value(set.x(0, 0), set.x(1, 0)), pot.value(50.0, 48.0));
}

TEST(Snake, TensionResistsOnlyCompression) {
  // flat image: no image force; straight, evenly spaced: no rigidity force
  const Potential flat = paper_potential(cv::Mat(100, 100, CV_8UC1, cv::Scalar(128)));
  SnakeSet stretched;
  stretched.add_contour(line(40, 50, 60, 50), false);
  const Matrix2X centre = stretched.x.rowwise().mean().replicate(1, stretched.n_nodes());
  stretched.x = centre + 1.5 * (stretched.x - centre);
  Matrix2X alpha;
  snake_tension_forces(stretched, &alpha);
  EXPECT_EQ(alpha.cwiseAbs().maxCoeff(), 0.0);
  const Matrix2X before = stretched.x;
  SnakeOptions o;
  o.max_iterations = 50;
  evolve_snake(flat, o, &stretched);
  EXPECT_LT((stretched.x - before).cwiseAbs().maxCoeff(), 1e-12);

  SnakeSet compressed;
  compressed.add_contour(line(40, 50, 60, 50), false);
  compressed.x = centre + 0.5 * (compressed.x - centre);
  snake_tension_forces(compressed, &alpha);
  EXPECT_LT(alpha(0, 0), 0.0);  // eq. 8: the first node is pushed away from its neighbour
  EXPECT_GT(alpha.cwiseAbs().maxCoeff(), 0.1);
  const SnakeSummary s = evolve_snake(flat, SnakeOptions{}, &compressed);
  EXPECT_TRUE(s.converged);
  // it re-extends to (at most a little past) its rest length of 20 px and then feels nothing
  const Real length = compressed.x(0, compressed.n_nodes() - 1) - compressed.x(0, 0);
  EXPECT_GT(length, 19.5);
  EXPECT_LT(length, 20.5);
}

TEST(Snake, RigidityForceIsEquation10) {
  // closed wiggly contour with per-node b_i, against eq. 10 written out
  const int n = 40;
  Matrix2X p = circle(50, 50, 10, n);
  for (int k = 0; k < n; ++k) p.col(k) *= 1.0 + 0.05 * std::sin(5.0 * k);
  SnakeSet set;
  set.add_contour(p, true);
  for (int k = 0; k < n; ++k) set.b[k] = 0.2 + 0.1 * std::cos(3.0 * k);
  Matrix2X beta;
  snake_rigidity_forces(set, set.x, &beta);
  auto X = [&](int k) { return Eigen::Vector2d(set.x.col(((k % n) + n) % n)); };
  auto B = [&](int k) { return set.b[((k % n) + n) % n]; };
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d expected = B(i + 1) * (X(i + 2) - 2 * X(i + 1) + X(i)) -
                                     2 * B(i) * (X(i + 1) - 2 * X(i) + X(i - 1)) +
                                     B(i - 1) * (X(i) - 2 * X(i - 1) + X(i - 2));
    EXPECT_LT((beta.col(i) - expected).norm(), 1e-12) << i;
  }
}

TEST(Snake, StepIsSemiImplicitEquation13) {
  // (gamma/dt)(x1 - x0) + beta(x1) = alpha(x0) + f(x0), compressed springs, varying b, both kinds
  // (eq. 13 with alpha the restoring spring force of eq. 8, see docs/snakes.md)
  const Potential pot = paper_potential(disc_image(120, 120, 60, 60, 25));
  for (bool closed : {true, false}) {
    SnakeSet set;
    Matrix2X p = resample_polyline(circle(60, 60, 26, 64), 1.0, true);
    for (Index k = 0; k < p.cols(); ++k) p.col(k) *= 1.0 + 0.01 * std::sin(7.0 * k);
    set.add_contour(p, closed);
    set.rest_length *= 1.2;
    for (Index k = 0; k < set.n_nodes(); ++k) set.b[k] = 0.3 + 0.2 * std::sin(1.0 * k);
    const Matrix2X x0 = set.x;
    Matrix2X alpha0, beta1;
    snake_tension_forces(set, &alpha0);
    ASSERT_GT(alpha0.cwiseAbs().maxCoeff(), 0.01);
    SnakeOptions o;
    o.max_iterations = 1;
    ASSERT_TRUE(evolve_snake(pot, o, &set).status.ok);
    snake_rigidity_forces(set, set.x, &beta1);
    Real worst = 0;
    for (Index i = 0; i < set.n_nodes(); ++i) {
      const Eigen::Vector2d f0 = -o.p * pot.gradient(x0(0, i), x0(1, i));
      const Eigen::Vector2d r = o.gamma_over_dt * (set.x.col(i) - x0.col(i)) + beta1.col(i) - alpha0.col(i) - f0;
      worst = std::max(worst, r.norm());
    }
    EXPECT_LT(worst, 1e-10) << (closed ? "closed" : "open");
  }
}

// two dark bands; contours on their top edges
struct TwoBands {
  static cv::Mat frame(int second_top) { return bands_image(200, 200, {{40, 70}, {second_top, second_top + 30}}); }
};

TEST(Snake, SeparateContoursInOneSetAreIndependent) {
  SnakeSet set;
  set.add_contour(line(20, 41.0, 180, 41.0), false);
  set.add_contour(line(20, 111.0, 180, 111.0), false);
  ASSERT_TRUE(evolve_snake(paper_potential(TwoBands::frame(110)), SnakeOptions{}, &set).converged);
  EXPECT_LT((set.contour_nodes(0).row(1).array() - 39.5).abs().maxCoeff(), 0.5);
  EXPECT_LT((set.contour_nodes(1).row(1).array() - 109.5).abs().maxCoeff(), 0.5);

  // the same number of steps on the same frame and on one where only the second feature moved
  // 2 px: the first contour ends bit for bit where it would have, the second follows its feature
  SnakeOptions o;
  o.max_iterations = 400;
  o.tolerance = 0.0;
  SnakeSet still = set, moved = set;
  evolve_snake(paper_potential(TwoBands::frame(110)), o, &still);
  evolve_snake(paper_potential(TwoBands::frame(112)), o, &moved);
  EXPECT_LT((moved.contour_nodes(0) - still.contour_nodes(0)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((moved.contour_nodes(1).row(1).array() - 111.5).abs().maxCoeff(), 0.5);
  EXPECT_GT((moved.contour_nodes(1) - still.contour_nodes(1)).cwiseAbs().maxCoeff(), 1.5);
}

TEST(Snake, BreakInsideOneContourEqualsTwoContours) {
  const Matrix2X a = line(20, 41.0, 180, 41.0), b = line(20, 111.0, 180, 111.0);
  Matrix2X joined(2, a.cols() + b.cols());
  joined << a, b;
  const Index last_of_a = static_cast<Index>(a.cols()) - 1;
  const Potential pot = paper_potential(TwoBands::frame(113));
  SnakeOptions o;
  o.max_iterations = 300;
  o.tolerance = 0.0;

  SnakeSet two;
  two.add_contour(a, false);
  two.add_contour(b, false);
  evolve_snake(pot, o, &two);

  SnakeSet broken;
  broken.add_contour(joined, false);
  ASSERT_TRUE(broken.break_after(last_of_a));
  evolve_snake(pot, o, &broken);
  EXPECT_LT((broken.x - two.x).cwiseAbs().maxCoeff(), 1e-9);

  // the paper's literal "a_i = b_i = 0" keeps node i bent with nodes i+1, i+2 through b_{i+1}
  SnakeSet literal;
  literal.add_contour(joined, false);
  literal.a[last_of_a] = 0.0;
  literal.b[last_of_a] = 0.0;
  evolve_snake(pot, o, &literal);
  EXPECT_GT((literal.x - two.x).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_FALSE(broken.break_after(broken.n_nodes() - 1));  // no spring after an open end
}

TEST(Snake, FactorsOncePerContourSet) {
  SnakeSet set;
  set.add_contour(line(20, 41.0, 180, 41.0), false);
  set.add_contour(resample_polyline(circle(100, 150, 20, 32), 1.0, true), true);
  int total = 0;
  for (int frame = 0; frame < 5; ++frame) {
    const SnakeSummary s = evolve_snake(paper_potential(TwoBands::frame(110 + frame)), SnakeOptions{}, &set);
    ASSERT_TRUE(s.status.ok) << s.status.message;
    EXPECT_GT(s.iterations, 0);
    EXPECT_EQ(s.factorizations, frame == 0 ? 1 : 0);
    total += s.factorizations;
  }
  EXPECT_EQ(total, 1);
  EXPECT_EQ(set.n_factorizations, 1);

  // moving nodes, changing a or p (right-hand side only) keeps the factorisation
  set.x.array() += 0.5;
  set.a.array() *= 2.0;
  SnakeOptions o;
  o.p = 0.002;
  EXPECT_EQ(evolve_snake(paper_potential(TwoBands::frame(110)), o, &set).factorizations, 0);
  // a copy shares it
  SnakeSet copy = set;
  EXPECT_EQ(evolve_snake(paper_potential(TwoBands::frame(110)), o, &copy).factorizations, 0);
  // what the matrix depends on forces a new one: b, gamma/dt, the model
  set.b[5] = 0.7;
  EXPECT_EQ(evolve_snake(paper_potential(TwoBands::frame(110)), o, &set).factorizations, 1);
  o.gamma_over_dt = 0.8;
  EXPECT_EQ(evolve_snake(paper_potential(TwoBands::frame(110)), o, &set).factorizations, 1);
  EXPECT_EQ(set.n_factorizations, 3);
}

TEST(Snake, FixedEndsStayPut) {
  const Potential pot = paper_potential(bands_image(200, 160, {{60, 100}}));
  for (SnakeModel model : {SnakeModel::terzopoulos_waters, SnakeModel::kass_witkin_terzopoulos}) {
    SnakeSet set;
    set.add_contour(line(20, 61.5, 180, 61.5), false);
    set.contours[0].fixed_begin = set.contours[0].fixed_end = true;
    const Matrix2X x0 = set.x;
    SnakeOptions o;
    o.model = model;
    const SnakeSummary s = evolve_snake(pot, o, &set);
    ASSERT_TRUE(s.status.ok) << s.status.message;
    const Index last = set.n_nodes() - 1;
    EXPECT_EQ(set.x.col(0), x0.col(0));
    EXPECT_EQ(set.x.col(last), x0.col(last));
    EXPECT_LT(std::abs(set.x(1, last / 2) - 59.5), 0.5);  // the middle still finds the edge
  }
}

TEST(Snake, ResamplePolylineSpacesNodesAboutOnePixel) {
  Matrix2X l(2, 3);
  l << 0, 10, 10, 0, 0, 5;
  const Matrix2X open = resample_polyline(l, 1.0, false);
  ASSERT_EQ(open.cols(), 16);
  EXPECT_EQ(open.col(0), l.col(0));
  EXPECT_LT((open.col(15) - l.col(2)).norm(), 1e-12);
  for (Index k = 0; k + 1 < open.cols(); ++k) {
    const Real d = (open.col(k + 1) - open.col(k)).norm();
    EXPECT_GT(d, 0.7);  // a chord across the corner is shorter than 1
    EXPECT_LT(d, 1.0 + 1e-12);
  }
  Matrix2X sq(2, 4);
  sq << 0, 4, 4, 0, 0, 0, 4, 4;
  const Matrix2X closed = resample_polyline(sq, 1.0, true);
  ASSERT_EQ(closed.cols(), 16);
  EXPECT_NEAR((closed.col(15) - closed.col(0)).norm(), 1.0, 1e-12);  // first not repeated
}

TEST(Snake, InvalidOptionsAndSetsGiveClearErrors) {
  std::string why;
  SnakeOptions o;
  EXPECT_TRUE(o.is_valid(&why));
  o.gamma_over_dt = 0.0;
  EXPECT_FALSE(o.is_valid(&why));
  EXPECT_NE(why.find("gamma_over_dt"), std::string::npos) << why;
  o = SnakeOptions{};
  o.max_iterations = 0;
  EXPECT_FALSE(o.is_valid(&why));
  EXPECT_NE(why.find("max_iterations"), std::string::npos) << why;
  o = SnakeOptions{};
  o.tolerance = -1.0;
  EXPECT_FALSE(o.is_valid(&why));
  EXPECT_NE(why.find("tolerance"), std::string::npos) << why;
  o = SnakeOptions{};
  o.p = std::nan("");
  EXPECT_FALSE(o.is_valid(&why));
  EXPECT_NE(why.find("SnakeOptions.p"), std::string::npos) << why;

  const Potential pot = paper_potential(bands_image(50, 50, {{20, 30}}));
  SnakeSet set;
  set.add_contour(line(10, 21, 40, 21), false);
  const Matrix2X before = set.x;
  o = SnakeOptions{};
  o.gamma_over_dt = -1.0;
  SnakeSummary s = evolve_snake(pot, o, &set);
  EXPECT_FALSE(s.status.ok);
  EXPECT_NE(s.status.message.find("gamma_over_dt"), std::string::npos);
  EXPECT_EQ(set.x, before);  // nothing moved

  SnakeSet bad = set;
  bad.b[3] = -0.5;
  s = evolve_snake(pot, SnakeOptions{}, &bad);
  EXPECT_FALSE(s.status.ok);
  EXPECT_NE(s.status.message.find(">= 0"), std::string::npos) << s.status.message;

  bad = set;
  bad.rest_length.conservativeResize(3);
  EXPECT_FALSE(bad.is_valid(&why));
  EXPECT_NE(why.find("sizes disagree"), std::string::npos) << why;

  bad = set;
  bad.contours[0].size -= 1;
  EXPECT_FALSE(bad.is_valid(&why));
  EXPECT_NE(why.find("cover"), std::string::npos) << why;

  SnakeSet tiny;
  tiny.add_contour(line(10, 21, 11, 21), true);
  EXPECT_FALSE(tiny.is_valid(&why));
  EXPECT_NE(why.find("at least 3"), std::string::npos) << why;

  SnakeSet short_open;
  short_open.add_contour(line(10, 21, 12, 21), false);
  o = SnakeOptions{};
  o.model = SnakeModel::kass_witkin_terzopoulos;
  s = evolve_snake(pot, o, &short_open);
  EXPECT_FALSE(s.status.ok);
  EXPECT_NE(s.status.message.find("at least 4 nodes"), std::string::npos) << s.status.message;

  s = evolve_snake(Potential{}, SnakeOptions{}, &set);
  EXPECT_FALSE(s.status.ok);
  EXPECT_NE(s.status.message.find("potential is empty"), std::string::npos);
  EXPECT_FALSE(evolve_snake(pot, SnakeOptions{}, nullptr).status.ok);
}

}  // namespace
}  // namespace physface
