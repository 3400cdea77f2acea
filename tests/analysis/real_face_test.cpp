// Facial analysis on a real face (issue 20): dlib's landmarks on scikit-image's astronaut photograph
// (public domain, tests/data/analysis/PROVENANCE.md), the snakes held to them, and the model-based
// estimator on the landmark contours. A still photograph, and the same photograph moved rigidly, must
// read as no expression at all, with the head motion recovered.
#include <gtest/gtest.h>

#include "support/cli.h"
#include "support/files.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "physface/analysis/feature_tracker.h"
#include "physface/analysis/landmarks.h"
#include "physface/analysis/snake.h"
#include "physface/analysis/synthetic.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using physface::Index;
using physface::Matrix2X;
using physface::Real;
constexpr auto sh = physface::test::run_physface;

const std::string kAstronaut = std::string(PHYSFACE_TEST_DATA) + "/analysis/astronaut.png";
// where the astronaut's face is in the 512 x 512 photograph (checked by eye on the landmarks)
const Eigen::Vector2d kFaceCentre(222, 128);

std::string dir(const std::string& name) { return physface::test::fresh_dir("physface_real_face_test", name); }
using physface::test::read_json;

struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  double at(std::size_t row, const std::string& col) const {
    for (std::size_t c = 0; c < header.size(); ++c)
      if (header[c] == col) return rows.at(row).at(c);
    ADD_FAILURE() << "no column " << col;
    return NAN;
  }
};

Table read_csv(const std::string& path) {
  Table t;
  std::ifstream f(path);
  std::string line, cell;
  std::getline(f, line);
  std::stringstream h(line);
  while (std::getline(h, cell, ',')) t.header.push_back(cell);
  while (std::getline(f, line)) {
    std::stringstream r(line);
    t.rows.emplace_back();
    while (std::getline(r, cell, ',')) t.rows.back().push_back(std::stod(cell));
  }
  return t;
}

cv::Mat astronaut_grey() {
  cv::Mat rgb = cv::imread(kAstronaut, cv::IMREAD_COLOR), grey;
  if (rgb.empty()) return rgb;
  cv::cvtColor(rgb, grey, cv::COLOR_BGR2GRAY);
  return grey;
}

physface::LandmarkDetector& detector() {
  static physface::LandmarkDetector d;
  if (!d.loaded()) {
    const physface::Status s = d.load(physface::find_landmark_model());
    EXPECT_TRUE(s.ok) << s.message;
  }
  return d;
}

TEST(Landmarks, PickTheRealFaceOfTheFullPhotograph) {
  const cv::Mat grey = astronaut_grey();
  ASSERT_FALSE(grey.empty()) << kAstronaut;
  const std::vector<physface::FaceLandmarks> all = detector().detect_all(grey);
  ASSERT_GE(all.size(), 1u);
  // the most confident detection is the astronaut's face, not the background's false faces
  const physface::FaceLandmarks& f = all.front();
  EXPECT_GT(f.score, 1.0);
  ASSERT_EQ(f.points.cols(), physface::kLandmarkCount);
  const Eigen::Vector2d centre = f.points.rowwise().mean();
  EXPECT_LT((centre - kFaceCentre).norm(), 10.0) << centre.transpose();
  // anatomy in image order: the subject's right eye (36-41) is on the image's left, the brows above
  // the eyes, the mouth below the nose
  EXPECT_LT(f.points(0, 36), f.points(0, 45));
  EXPECT_LT(f.points(1, 19), f.points(1, 37));
  EXPECT_LT(f.points(1, 33), f.points(1, 51));
  EXPECT_GT(physface::interocular_distance(f.points), 40.0);
  for (std::size_t k = 1; k < all.size(); ++k) EXPECT_LT(all[k].score, f.score);
}

TEST(Landmarks, ContoursNameEachFeatureOnce) {
  Matrix2X p(2, physface::kLandmarkCount);
  for (Index i = 0; i < p.cols(); ++i) p.col(i) = Eigen::Vector2d(i, 2 * i);
  const std::vector<physface::FeatureContour> cs = physface::contours_from_landmarks(p);
  ASSERT_EQ(cs.size(), physface::landmark_contours().size());
  std::vector<int> uses(physface::kLandmarkCount, 0);
  for (std::size_t k = 0; k < cs.size(); ++k) {
    const physface::LandmarkContour& d = physface::landmark_contours()[k];
    EXPECT_EQ(cs[k].name, d.name);
    EXPECT_EQ(cs[k].closed, d.closed);
    ASSERT_EQ(cs[k].points.cols(), static_cast<Index>(d.ids.size()));
    for (std::size_t j = 0; j < d.ids.size(); ++j) {
      EXPECT_EQ(cs[k].points(0, static_cast<Index>(j)), d.ids[j]);
      ++uses[static_cast<std::size_t>(d.ids[j])];
    }
  }
  for (int u : uses) EXPECT_EQ(u, 1);
  EXPECT_TRUE(physface::contours_from_landmarks(Matrix2X(2, 5)).empty());
}

// A snake on a flat potential has no image force: anchored, it moves onto its anchors; free, it stays.
TEST(SnakeAnchors, HoldAContourToItsPrior) {
  const cv::Mat flat(64, 64, CV_8UC1, cv::Scalar(100));
  physface::Potential pot;
  ASSERT_TRUE(physface::compute_potential(flat, physface::PotentialOptions{}, &pot).ok);
  Matrix2X line(2, 20);
  for (Index i = 0; i < 20; ++i) line.col(i) = Eigen::Vector2d(20 + i, 30);
  physface::SnakeSet set;
  set.add_contour(line, false);
  physface::SnakeOptions o;
  o.max_iterations = 400;
  o.tolerance = 1e-9;
  physface::SnakeSet free = set;
  physface::evolve_snake(pot, o, &free);
  EXPECT_LT((free.x - line).cwiseAbs().maxCoeff(), 1e-9);
  set.anchor = line;
  set.anchor.row(1).array() += 3.0;  // the prior 3 px lower
  set.anchor_stiffness.setConstant(0.1);
  const physface::SnakeSummary s = physface::evolve_snake(pot, o, &set);
  ASSERT_TRUE(s.status.ok) << s.status.message;
  EXPECT_LT((set.x - set.anchor).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_EQ(s.factorizations, 1);
  // a new anchor reuses the factorisation; a new stiffness does not
  set.anchor.row(0).array() += 1.0;
  EXPECT_EQ(physface::evolve_snake(pot, o, &set).factorizations, 0);
  set.anchor_stiffness.setConstant(0.2);
  EXPECT_EQ(physface::evolve_snake(pot, o, &set).factorizations, 1);
  set.anchor_stiffness[3] = -1;
  EXPECT_FALSE(physface::evolve_snake(pot, o, &set).status.ok);
}

// The photograph through `analyze`: every contraction must stay near 0 (the face does not change)
void expect_no_expression(const Table& t, Real tolerance) {
  for (std::size_t c = 1; c < t.header.size(); ++c) {
    const std::string& h = t.header[c];
    if (h.rfind("head_", 0) == 0 || h == "rms_residual_px" || h == "confidence" || h == "flagged") continue;
    const Real tol = h == "jaw_deg" ? 1.0 : tolerance;
    for (std::size_t k = 0; k < t.rows.size(); ++k) EXPECT_LE(std::abs(t.rows[k][c]), tol) << h << " frame " << k;
  }
}

TEST(RealFace, StillPhotographShowsNoExpression) {
  const std::string d = dir("still");
  const cv::Mat grey = astronaut_grey();
  ASSERT_FALSE(grey.empty());
  fs::create_directories(d + "/frames");
  for (int k = 0; k < 3; ++k) ASSERT_TRUE(cv::imwrite(d + "/frames/f" + std::to_string(k) + ".png", grey));
  const physface::test::CliRun r = sh("analyze " + d + "/frames --auto-init --no-panels -o " + d + "/out");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("face found at (179, 83)"), std::string::npos) << r.output;
  const Table t = read_csv(d + "/out/contractions_model.csv");
  ASSERT_EQ(t.rows.size(), 3u);
  expect_no_expression(t, 0.05);
  const json summary = read_json(d + "/out/summary.json");
  EXPECT_EQ(summary["flagged_frames"], 0);
  EXPECT_EQ(summary["features"], "landmarks (dlib 68-point predictor)");
  EXPECT_FALSE(fs::exists(d + "/out/contractions_rules.csv"));
}

// The rigid-motion case: the photograph moved by up to 8 px, zoomed 8 % and rolled 5 degrees
// about the face. Nothing changes on the face, so every contraction stays near 0; the head pose is
// the applied motion, and no contour strays from its landmark outline.
TEST(RealFace, RigidMotionIsHeadPoseNotExpression) {
  const std::string d = dir("rigid");
  const cv::Mat grey = astronaut_grey();
  ASSERT_FALSE(grey.empty());
  fs::create_directories(d + "/frames");
  const int n = 8;
  const Eigen::Vector2d c(127.5, 127.5);  // the face centre in the 256 x 256 frame
  std::vector<physface::HeadPose> truth;
  for (int k = 0; k < n; ++k) {
    const Real s = std::sin(0.5 * M_PI * k / (n - 1));
    physface::HeadPose p;
    p.tx = 8 * s;
    p.ty = -6 * s;
    p.scale = 1 + 0.08 * s;
    p.roll_deg = 5 * s;
    truth.push_back(p);
    // photo -> frame: twice the size about the face, the face at the frame centre, then the pose
    const Real a = p.roll_deg * M_PI / 180.0;
    Eigen::Matrix2d R;
    R << std::cos(a), std::sin(a), -std::sin(a), std::cos(a);
    const Eigen::Matrix2d L = p.scale * R * 2.0;
    const Eigen::Vector2d off = c + Eigen::Vector2d(p.tx, p.ty) - L * kFaceCentre;
    const cv::Mat M = (cv::Mat_<double>(2, 3) << L(0, 0), L(0, 1), off.x(), L(1, 0), L(1, 1), off.y());
    cv::Mat frame;
    cv::warpAffine(grey, frame, M, cv::Size(256, 256), cv::INTER_CUBIC, cv::BORDER_REPLICATE);
    char name[32];
    std::snprintf(name, sizeof name, "/frames/f%02d.png", k);
    ASSERT_TRUE(cv::imwrite(d + name, frame));
  }
  const physface::test::CliRun r = sh("analyze " + d + "/frames --auto-init --no-panels -o " + d + "/out");
  ASSERT_EQ(r.code, 0) << r.output;
  const Table t = read_csv(d + "/out/contractions_model.csv");
  ASSERT_EQ(t.rows.size(), static_cast<std::size_t>(n));
  expect_no_expression(t, 0.05);
  const json summary = read_json(d + "/out/summary.json");
  EXPECT_EQ(summary["flagged_frames"], 0);
  EXPECT_LE(summary["landmarks"]["largest_prior_distance_px"].get<double>(), 2.0);
  const Eigen::Vector2d h(summary["head_centre_px"][0].get<double>(), summary["head_centre_px"][1].get<double>());
  // compare the estimated and the applied motion where the face is: a box of 120 px about its centre
  for (int k = 1; k < n; ++k) {
    physface::HeadPose est;
    est.tx = t.at(k, "head_tx_px");
    est.ty = t.at(k, "head_ty_px");
    est.roll_deg = t.at(k, "head_roll_deg");
    est.scale = t.at(k, "head_scale");
    EXPECT_NEAR(est.roll_deg, truth[k].roll_deg, 1.0) << "frame " << k;
    EXPECT_NEAR(est.scale, truth[k].scale, 0.01) << "frame " << k;
    Matrix2X box(2, 4), moved_true, moved_est;
    box << c.x() - 60, c.x() + 60, c.x() + 60, c.x() - 60, c.y() - 60, c.y() - 60, c.y() + 60, c.y() + 60;
    moved_true = moved_est = box;
    physface::apply_head_pose(truth[k], c, &moved_true);
    physface::apply_head_pose(est, h, &moved_est);
    // dlib's landmarks are not exactly equivariant: the face centre within 1 px, the central
    // 120 px within 1.5 px (docs/analysis.md has the measured figures)
    EXPECT_LE((moved_true - moved_est).colwise().norm().maxCoeff(), 1.5) << "frame " << k;
    Matrix2X centre_true(2, 1), centre_est(2, 1);
    centre_true.col(0) = centre_est.col(0) = c;
    physface::apply_head_pose(truth[k], c, &centre_true);
    physface::apply_head_pose(est, h, &centre_est);
    EXPECT_LE((centre_true - centre_est).norm(), 1.0) << "frame " << k;
  }
}

// The landmark path on an expression with known truth: the model's own smile rendered without
// make-up (synth-video --bare), analysed as footage (no camera file, dlib's landmarks). The
// zygomaticus must follow the truth; docs/analysis.md reports all six expressions.
TEST(RealFace, LandmarksFollowABareSkinSmile) {
  const std::string d = dir("smile");
  ASSERT_EQ(sh("synth-video --expression happiness --frames 12 --noise 5 --bare -o " + d + "/seq").code, 0);
  fs::create_directories(d + "/frames");
  for (const auto& e : fs::directory_iterator(d + "/seq/frames")) fs::copy_file(e.path(), d + "/frames/" + e.path().filename().string());
  const physface::test::CliRun r = sh("analyze " + d + "/frames --auto-init --no-panels -o " + d + "/out");
  ASSERT_EQ(r.code, 0) << r.output;
  const Table truth = read_csv(d + "/seq/truth.csv"), est = read_csv(d + "/out/contractions_model.csv");
  ASSERT_EQ(truth.rows.size(), est.rows.size());
  for (const char* m : {"zygomatic_major_right", "zygomatic_major_left"}) {
    double ss = 0, st = 0, se = 0, stt = 0, see = 0, ste = 0;
    const double n = static_cast<double>(truth.rows.size());
    for (std::size_t k = 0; k < truth.rows.size(); ++k) {
      const double t = truth.at(k, m), e = est.at(k, m);
      ss += (t - e) * (t - e);
      st += t, se += e, stt += t * t, see += e * e, ste += t * e;
    }
    const double rms = std::sqrt(ss / n);
    const double corr = (ste - st * se / n) / std::sqrt((stt - st * st / n) * (see - se * se / n));
    // measured: RMS 0.12-0.15, r 0.86-0.94 (the onset is missed below the noise threshold)
    EXPECT_LE(rms, 0.2) << m;
    EXPECT_GE(corr, 0.8) << m;
  }
}

// Frames without a face: the detector misses them, confidence falls to 0 and the run is refused.
TEST(RealFace, MostlyLostTrackingExitsThree) {
  const std::string d = dir("lost");
  const cv::Mat grey = astronaut_grey();
  ASSERT_FALSE(grey.empty());
  fs::create_directories(d + "/frames");
  cv::Mat crop = grey(cv::Rect(94, 0, 256, 256)).clone();
  ASSERT_TRUE(cv::imwrite(d + "/frames/f0.png", crop));
  for (int k = 1; k < 4; ++k) ASSERT_TRUE(cv::imwrite(d + "/frames/f" + std::to_string(k) + ".png", cv::Mat(256, 256, CV_8UC1, cv::Scalar(128))));
  const physface::test::CliRun r = sh("analyze " + d + "/frames --auto-init --no-panels -o " + d + "/out");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("tracking lost in 3 of 4 frames"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d + "/out"));
}

}  // namespace
