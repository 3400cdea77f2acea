// scikit-image's published active_contour reference cases (test_active_contour_model.py:
// test_periodic_reference, test_fixed_reference, test_free_reference), reproduced by the KWT model
// with our own potential (Gaussian + Sobel, bilinear sampling) instead of skimage's quadratic
// spline. Expected node lists were written by skimage 0.19.3 itself (tests/data/analysis/
// make_skimage_reference.py); this test needs no Python.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "physface/analysis/potential.h"
#include "physface/analysis/snake.h"

namespace physface {
namespace {

struct Reference {
  nlohmann::json json;
  cv::Mat image;
  Matrix2X init;      // (x, y) = (column, row)
  Matrix2X expected;  // skimage's output
};

std::string data_path(const std::string& file) { return std::string(PHYSFACE_TEST_DATA) + "/analysis/" + file; }

Matrix2X rc_to_xy(const nlohmann::json& rc) {
  Matrix2X m(2, static_cast<Eigen::Index>(rc.size()));
  for (std::size_t k = 0; k < rc.size(); ++k) {
    m(0, static_cast<Eigen::Index>(k)) = rc[k][1].get<Real>();
    m(1, static_cast<Eigen::Index>(k)) = rc[k][0].get<Real>();
  }
  return m;
}

Reference load(const std::string& name) {
  Reference r;
  std::ifstream in(data_path("skimage_" + name + ".json"));
  EXPECT_TRUE(in.good()) << "missing " << data_path("skimage_" + name + ".json");
  if (!in.good()) return r;
  r.json = nlohmann::json::parse(in);
  r.image = cv::imread(data_path(r.json["image"].get<std::string>()), cv::IMREAD_UNCHANGED);
  EXPECT_FALSE(r.image.empty()) << "cannot read " << r.json["image"];
  r.init = rc_to_xy(r.json["init_rc"]);
  r.expected = rc_to_xy(r.json["expected_rc"]);
  return r;
}

// skimage's preprocessing of the test: (rgb2gray), gaussian(sigma) on 0..1 floats, then
// active_contour's edge map w_line * I + w_edge * sobel(I), which is -P
Potential reference_potential(const Reference& r) {
  PotentialOptions po;
  po.grey = GreyConversion::bt709;
  po.intensity_scale = 1.0 / 255.0;
  po.smoothing = Smoothing::gaussian;
  po.sigma = r.json["gaussian_sigma"].get<Real>();
  po.edge = EdgeOperator::sobel;
  po.w_line = r.json["params"]["w_line"].get<Real>();
  po.w_edge = r.json["params"]["w_edge"].get<Real>();
  Status status;
  Potential p = compute_potential(r.image, po, &status);
  EXPECT_TRUE(status.ok) << status.message;
  return p;
}

SnakeSet reference_set(const Reference& r) {
  const std::string bc = r.json["params"]["boundary_condition"].get<std::string>();
  SnakeSet set;
  set.add_contour(r.init, bc == "periodic", r.json["params"]["alpha"].get<Real>(), r.json["params"]["beta"].get<Real>());
  set.contours[0].fixed_begin = bc.rfind("fixed", 0) == 0;
  set.contours[0].fixed_end = bc.size() >= 5 && bc.compare(bc.size() - 5, 5, "fixed") == 0;
  return set;
}

SnakeOptions skimage_options(const Reference& r) {
  SnakeOptions o;
  o.model = SnakeModel::kass_witkin_terzopoulos;
  o.gamma_over_dt = r.json["params"]["gamma"].get<Real>();
  o.p = 1.0;  // skimage's force is the gradient of its edge map, unscaled
  o.max_step = r.json["max_px_move"].get<Real>();
  o.max_iterations = 2500;
  o.tolerance = r.json["convergence"].get<Real>();
  o.convergence_history = 10;
  return o;
}

struct Errors {
  Real max_all = 0, mean_all = 0, max_first10 = 0;
};

Errors compare(const Matrix2X& got, const Matrix2X& expected) {
  Errors e;
  const Eigen::VectorXd d = (got - expected).colwise().norm().transpose();
  e.max_all = d.maxCoeff();
  e.mean_all = d.mean();
  e.max_first10 = d.head(10).maxCoeff();
  return e;
}

class SkimageReference : public ::testing::TestWithParam<const char*> {};

// Same dynamics, same number of steps as skimage ran: every node within 2 px.
TEST_P(SkimageReference, AllNodesWithin2pxAtSkimagesIterationCount) {
  const Reference r = load(GetParam());
  ASSERT_FALSE(r.image.empty());
  const Potential potential = reference_potential(r);
  SnakeSet set = reference_set(r);
  SnakeOptions o = skimage_options(r);
  o.max_iterations = r.json["iterations"].get<int>();
  o.tolerance = 0.0;  // run exactly that many steps
  const SnakeSummary s = evolve_snake(potential, o, &set);
  ASSERT_TRUE(s.status.ok) << s.status.message;
  EXPECT_EQ(s.iterations, o.max_iterations);
  const Errors e = compare(set.x, r.expected);
  std::printf("[ skimage ] %-8s %d steps: max %.3f px, mean %.3f px, first-10 max %.3f px\n", GetParam(),
              s.iterations, e.max_all, e.mean_all, e.max_first10);
  EXPECT_LT(e.max_all, 2.0);
  if (set.contours[0].fixed_begin) {
    EXPECT_EQ(set.x.col(0), r.init.col(0));
  }
}

// skimage's own stopping rule: the snake stops at a different step (the reference is not an
// equilibrium, see docs/snakes.md), so only the published first-10-node check is asserted.
TEST_P(SkimageReference, FirstTenNodesWithin2pxWithSkimagesConvergenceTest) {
  const Reference r = load(GetParam());
  ASSERT_FALSE(r.image.empty());
  const Potential potential = reference_potential(r);
  SnakeSet set = reference_set(r);
  const SnakeSummary s = evolve_snake(potential, skimage_options(r), &set);
  ASSERT_TRUE(s.status.ok) << s.status.message;
  const Errors e = compare(set.x, r.expected);
  std::printf("[ skimage ] %-8s own stop after %d steps (skimage: %d)%s: max %.3f px, mean %.3f px, "
              "first-10 max %.3f px\n",
              GetParam(), s.iterations, r.json["iterations"].get<int>(), s.converged ? "" : " (not converged)",
              e.max_all, e.mean_all, e.max_first10);
  EXPECT_LT(e.max_first10, 2.0);
}

INSTANTIATE_TEST_SUITE_P(Cases, SkimageReference, ::testing::Values("periodic", "fixed", "free"));

}  // namespace
}  // namespace physface
