// Image potential (T&W90 §6.3, §6.5): sampling, edge placement, filters, errors.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include <opencv2/core.hpp>

#include "physface/analysis/potential.h"

namespace physface {
namespace {

// P = 2x - 3y + 5 on a 7 x 5 grid
Potential ramp(GradientSampling sampling) {
  const int w = 7, h = 5;
  std::vector<Real> v(w * h);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) v[j * w + i] = 2.0 * i - 3.0 * j + 5.0;
  return Potential::from_grid(w, h, v, sampling);
}

TEST(Potential, BilinearSamplingReproducesLinearRamp) {
  for (GradientSampling sampling : {GradientSampling::interpolated_central, GradientSampling::bilinear_derivative}) {
    const Potential p = ramp(sampling);
    for (Real x = 0.0; x <= 6.0; x += 0.37) {
      for (Real y = 0.0; y <= 4.0; y += 0.29) {
        EXPECT_NEAR(p.value(x, y), 2.0 * x - 3.0 * y + 5.0, 1e-12) << x << "," << y;
        const Eigen::Vector2d g = p.gradient(x, y);
        EXPECT_NEAR(g.x(), 2.0, 1e-12);
        EXPECT_NEAR(g.y(), -3.0, 1e-12);
      }
    }
    // outside the grid: value clamped to the border, no force
    EXPECT_NEAR(p.value(-3.0, 1.0), p.value(0.0, 1.0), 1e-12);
    EXPECT_EQ(p.gradient(-0.5, 1.0), Eigen::Vector2d::Zero());
    EXPECT_EQ(p.gradient(3.0, 4.5), Eigen::Vector2d::Zero());
  }
}

TEST(Potential, ComputedFromRampImageIsExact) {
  // I = 10 + 3x + 2y; unsmoothed P = -I, sampled anywhere inside is exact
  cv::Mat img(20, 30, CV_8UC1);
  for (int r = 0; r < img.rows; ++r)
    for (int c = 0; c < img.cols; ++c) img.at<unsigned char>(r, c) = static_cast<unsigned char>(10 + 3 * c + 2 * r);
  PotentialOptions o;
  o.smoothing = Smoothing::none;
  o.w_line = 1.0;
  o.w_edge = 0.0;
  Status st;
  const Potential p = compute_potential(img, o, &st);
  ASSERT_TRUE(st.ok) << st.message;
  EXPECT_NEAR(p.value(12.25, 7.5), -(10 + 3 * 12.25 + 2 * 7.5), 1e-12);
  const Eigen::Vector2d g = p.gradient(0.3, 18.9);
  EXPECT_NEAR(g.x(), -3.0, 1e-12);
  EXPECT_NEAR(g.y(), -2.0, 1e-12);
}

// a vertical step edge between columns 31 and 32, i.e. at x = 31.5
cv::Mat step_image() {
  cv::Mat img(32, 64, CV_8UC1, cv::Scalar(50));
  img.colRange(32, 64).setTo(200);
  return img;
}

Real argmin_along_x(const Potential& p, Real y, Real x0, Real x1) {
  Real best_x = x0, best = p.value(x0, y);
  for (Real x = x0; x <= x1; x += 0.01) {
    if (p.value(x, y) < best) {
      best = p.value(x, y);
      best_x = x;
    }
  }
  return best_x;
}

TEST(Potential, StepEdgePotentialHasItsMinimumOnTheEdge) {
  const PotentialOptions paper;  // two 4-neighbour passes, forward difference, centred
  Status st;
  const Potential p = compute_potential(step_image(), paper, &st);
  ASSERT_TRUE(st.ok) << st.message;
  EXPECT_NEAR(argmin_along_x(p, 16.0, 20.0, 44.0), 31.5, 0.011);
  // a ravine: P falls towards the edge from both sides, and there is no force along it
  EXPECT_LT(p.gradient(30.0, 16.0).x(), 0.0);
  EXPECT_GT(p.gradient(33.0, 16.0).x(), 0.0);
  EXPECT_NEAR(p.gradient(30.0, 16.0).y(), 0.0, 1e-12);
  EXPECT_LT(p.value(31.5, 16.0), -20.0);  // 150 grey levels spread over a few pixels
  EXPECT_NEAR(p.value(5.0, 16.0), 0.0, 1e-12);

  // the literal array placement sits half a pixel early
  PotentialOptions literal;
  literal.centre_forward_difference = false;
  EXPECT_NEAR(argmin_along_x(compute_potential(step_image(), literal), 16.0, 20.0, 44.0), 31.0, 0.011);

  // skimage's filters (Gaussian + Sobel) are centred by construction: the central difference gives
  // equal minima on both pixels beside the edge, so P is flat between them, and the interpolated
  // central-difference force vanishes at the edge itself
  PotentialOptions gs;
  gs.smoothing = Smoothing::gaussian;
  gs.sigma = 2.0;
  gs.edge = EdgeOperator::sobel;
  const Potential ps = compute_potential(step_image(), gs);
  EXPECT_NEAR(ps.value(31.0, 16.0), ps.value(32.0, 16.0), 1e-9);
  EXPECT_NEAR(ps.value(argmin_along_x(ps, 16.0, 20.0, 44.0), 16.0), ps.value(31.5, 16.0), 1e-9);
  EXPECT_GT(ps.value(30.9, 16.0), ps.value(31.5, 16.0));
  EXPECT_GT(ps.value(32.1, 16.0), ps.value(31.5, 16.0));
  EXPECT_LT(ps.gradient(31.4, 16.0).x(), 0.0);
  EXPECT_NEAR(ps.gradient(31.5, 16.0).x(), 0.0, 1e-9);
  EXPECT_GT(ps.gradient(31.6, 16.0).x(), 0.0);
}

TEST(Potential, FourNeighbourAveragingPreservesMeanAndSpreads) {
  // an impulse: two passes of the 5-point mean keep its mass and give variance 2 * 2/5 per axis
  cv::Mat img(21, 21, CV_64FC1, cv::Scalar(0));
  img.at<Real>(10, 10) = 1.0;
  PotentialOptions o;
  o.w_line = -1.0;  // P = +(G * I)
  o.w_edge = 0.0;
  const Potential p = compute_potential(img, o);
  ASSERT_FALSE(p.empty());
  Real mass = 0, var_x = 0;
  for (int j = 0; j < 21; ++j)
    for (int i = 0; i < 21; ++i) {
      mass += p.at(i, j);
      var_x += p.at(i, j) * (i - 10) * (i - 10);
    }
  EXPECT_NEAR(mass, 1.0, 1e-12);
  EXPECT_NEAR(var_x, 0.8, 1e-12);
  EXPECT_NEAR(p.at(10, 10), 0.2 * 0.2 + 4 * 0.2 * 0.2, 1e-12);  // centre after two passes
}

TEST(Potential, GaussianHasScipysKernel) {
  // scipy.ndimage.gaussian_filter: mass 1, variance ~ sigma^2, support radius int(4 sigma + 0.5)
  cv::Mat img(41, 41, CV_64FC1, cv::Scalar(0));
  img.at<Real>(20, 20) = 1.0;
  PotentialOptions o;
  o.smoothing = Smoothing::gaussian;
  o.sigma = 2.0;
  o.w_line = -1.0;
  o.w_edge = 0.0;
  const Potential p = compute_potential(img, o);
  ASSERT_FALSE(p.empty());
  Real mass = 0, var_x = 0;
  for (int j = 0; j < 41; ++j)
    for (int i = 0; i < 41; ++i) {
      mass += p.at(i, j);
      var_x += p.at(i, j) * (i - 20) * (i - 20);
    }
  EXPECT_NEAR(mass, 1.0, 1e-12);
  EXPECT_NEAR(var_x, 4.0, 4e-3);
  EXPECT_GT(p.at(20 + 8, 20), 0.0);
  EXPECT_EQ(p.at(20 + 9, 20), 0.0);
}

TEST(Potential, ColourConversions) {
  cv::Mat bgr(4, 4, CV_8UC3, cv::Scalar(10, 200, 41));  // B, G, R
  PotentialOptions o;
  o.smoothing = Smoothing::none;
  o.w_line = 1.0;
  o.w_edge = 0.0;
  o.grey = GreyConversion::bt709;
  EXPECT_NEAR(compute_potential(bgr, o).value(1, 1), -(0.2125 * 41 + 0.7154 * 200 + 0.0721 * 10), 1e-9);
  o.grey = GreyConversion::opencv;
  EXPECT_NEAR(compute_potential(bgr, o).value(1, 1), -std::round(0.299 * 41 + 0.587 * 200 + 0.114 * 10), 1e-9);
}

TEST(Potential, InvalidOptionsAndInputsGiveClearErrors) {
  std::string why;
  PotentialOptions o;
  o.smoothing = Smoothing::gaussian;
  o.sigma = 0.0;
  EXPECT_FALSE(o.is_valid(&why));
  EXPECT_NE(why.find("sigma"), std::string::npos) << why;
  o = PotentialOptions{};
  o.intensity_scale = -1.0;
  EXPECT_FALSE(o.is_valid(&why));
  EXPECT_NE(why.find("intensity_scale"), std::string::npos) << why;
  o = PotentialOptions{};
  o.four_neighbour_passes = -1;
  EXPECT_FALSE(o.is_valid(&why));
  EXPECT_NE(why.find("four_neighbour_passes"), std::string::npos) << why;
  EXPECT_TRUE(PotentialOptions{}.is_valid(&why));

  Status st;
  EXPECT_TRUE(compute_potential(cv::Mat(), PotentialOptions{}, &st).empty());
  EXPECT_FALSE(st.ok);
  EXPECT_NE(st.message.find("empty"), std::string::npos) << st.message;
  EXPECT_TRUE(compute_potential(cv::Mat(8, 8, CV_16UC1, cv::Scalar(0)), PotentialOptions{}, &st).empty());
  EXPECT_NE(st.message.find("unsupported image type"), std::string::npos) << st.message;
  o = PotentialOptions{};
  o.w_edge = std::nan("");
  EXPECT_TRUE(compute_potential(step_image(), o, &st).empty());
  EXPECT_NE(st.message.find("w_edge"), std::string::npos) << st.message;
}

}  // namespace
}  // namespace physface
