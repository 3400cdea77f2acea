// Tracking: 10 closed contours of ~100 nodes on a 256 x 256 sequence of slowly moving dark discs;
// per frame the potential is computed and the contours evolved to convergence (T&W90 §6.4). Checks
// that every frame converges, that the whole sequence factorises once, and that the contours stay
// on the edges. (Its speed is measured by `physface bench --suite analysis`, not here.)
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
constexpr Real kRadius = 16.0;  // perimeter ~100 px -> ~100 nodes at 1 px spacing

struct Frame {
  cv::Mat image;
  std::vector<Eigen::Vector2d> centres;
};

// dark discs (grey = coverage of a pixel-wide ramp across each rim) on a light background
Frame make_frame(int t) {
  Frame f;
  for (int k = 0; k < 10; ++k)
    f.centres.emplace_back(38.0 + 60.0 * (k % 4) + 0.3 * t, 50.0 + 78.0 * (k / 4) + 0.2 * t);
  f.image = cv::Mat(256, 256, CV_8UC1, cv::Scalar(200));
  for (const Eigen::Vector2d& c : f.centres) {
    const int x0 = static_cast<int>(c.x() - kRadius - 2), x1 = static_cast<int>(c.x() + kRadius + 3);
    const int y0 = static_cast<int>(c.y() - kRadius - 2), y1 = static_cast<int>(c.y() + kRadius + 3);
    for (int y = std::max(y0, 0); y < std::min(y1, 256); ++y)
      for (int x = std::max(x0, 0); x < std::min(x1, 256); ++x) {
        const Real inside = std::clamp(kRadius - std::hypot(x - c.x(), y - c.y()) + 0.5, 0.0, 1.0);
        f.image.at<unsigned char>(y, x) = static_cast<unsigned char>(std::lround(200.0 - 140.0 * inside));
      }
  }
  return f;
}

Real worst_radial_error(const SnakeSet& set, const Frame& f) {
  Real worst = 0;
  for (std::size_t k = 0; k < set.contours.size(); ++k) {
    const Matrix2X nodes = set.contour_nodes(static_cast<Index>(k));
    for (Index i = 0; i < nodes.cols(); ++i)
      worst = std::max(worst, std::abs((nodes.col(i) - f.centres[k]).norm() - kRadius));
  }
  return worst;
}

TEST(SnakeTracking, TenMovingContoursOfHundredNodesStayOnTheirEdges) {
  constexpr int kFrames = 40;
  std::vector<Frame> frames;
  for (int t = 0; t < kFrames; ++t) frames.push_back(make_frame(t));

  // initial contours drawn 1.5 px outside each disc, ~1 px node spacing
  SnakeSet set;
  for (const Eigen::Vector2d& c : frames[0].centres) {
    Matrix2X ring(2, 32);
    for (int k = 0; k < 32; ++k)
      ring.col(k) = c + (kRadius + 1.5) * Eigen::Vector2d(std::cos(2 * kPi * k / 32), std::sin(2 * kPi * k / 32));
    set.add_contour(resample_polyline(ring, 1.0, true), true);
  }
  ASSERT_GE(set.n_nodes(), 1000);

  const PotentialOptions po;
  const SnakeOptions so;
  Potential potential;  // reused frame to frame: its buffers are not reallocated
  int total_iterations = 0, max_iterations = 0, unconverged = 0;
  Real worst = 0;
  for (const Frame& f : frames) {
    ASSERT_TRUE(compute_potential(f.image, po, &potential).ok);
    const SnakeSummary s = evolve_snake(potential, so, &set);
    ASSERT_TRUE(s.status.ok) << s.status.message;
    total_iterations += s.iterations;
    max_iterations = std::max(max_iterations, s.iterations);
    unconverged += s.converged ? 0 : 1;
    if (&f != &frames[0]) worst = std::max(worst, worst_radial_error(set, f));
  }
  RecordProperty("snake_steps_per_frame", std::to_string(static_cast<Real>(total_iterations) / kFrames));
  RecordProperty("max_snake_steps", std::to_string(max_iterations));

  EXPECT_EQ(unconverged, 0);
  EXPECT_EQ(set.n_factorizations, 1);
  EXPECT_LT(worst, 0.5);
}

}  // namespace
}  // namespace physface
