// dlib's frontal face detector (HOG + linear SVM, Dalal-Triggs) and shape predictor (an ensemble
// of regression trees, Kazemi & Sullivan 2014) behind a small interface; see landmarks.h.
#include "physface/analysis/landmarks.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/opencv/cv_image.h>
#include <opencv2/imgproc.hpp>

namespace physface {

struct LandmarkDetector::Impl {
  // dlib's detector keeps scratch buffers, so detection is not const in dlib; one per detector
  mutable dlib::frontal_face_detector detector = dlib::get_frontal_face_detector();
  dlib::shape_predictor predictor;
  bool loaded = false;
};

std::string find_landmark_model() {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("PHYSFACE_DLIB_LANDMARKS"); env && *env) return env;
  std::error_code ec;
  const char* debian = "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";
  return fs::exists(debian, ec) ? debian : "";
}

LandmarkDetector::LandmarkDetector() : impl_(std::make_unique<Impl>()) {}
LandmarkDetector::~LandmarkDetector() = default;

Status LandmarkDetector::load(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (path.empty() || !fs::is_regular_file(path, ec))
    return Status::error((path.empty() ? std::string("the landmark model") : path) +
                         ": not found (Debian package libdlib-data, or set PHYSFACE_DLIB_LANDMARKS)");
  try {
    dlib::deserialize(path) >> impl_->predictor;
  } catch (const std::exception& e) {
    return Status::error(path + ": not a dlib shape predictor (" + std::string(e.what()).substr(0, 120) + ")");
  }
  if (impl_->predictor.num_parts() != kLandmarkCount)
    return Status::error(path + ": a shape predictor of " + std::to_string(impl_->predictor.num_parts()) +
                         " points; the analysis needs the 68-point (iBUG 300-W) model");
  impl_->loaded = true;
  return Status::success();
}

bool LandmarkDetector::loaded() const { return impl_->loaded; }

namespace {

FaceLandmarks shape_of(const dlib::full_object_detection& shape, const dlib::rectangle& r, Real score, Real scale) {
  FaceLandmarks f;
  f.score = score;
  // dlib's pixel coordinates are integer pixel indices (centres at integers), as ours
  f.box = Eigen::Vector4d(r.left(), r.top(), static_cast<Real>(r.width()), static_cast<Real>(r.height())) / scale;
  f.points.resize(2, kLandmarkCount);
  for (int i = 0; i < kLandmarkCount; ++i)
    f.points.col(i) = Eigen::Vector2d(shape.part(i).x(), shape.part(i).y()) / scale;
  return f;
}

}  // namespace

std::vector<FaceLandmarks> LandmarkDetector::detect_all(const cv::Mat& grey) const {
  std::vector<FaceLandmarks> out;
  if (!impl_->loaded || grey.empty() || grey.type() != CV_8UC1) return out;
  for (int level = 0; level < 2 && out.empty(); ++level) {
    cv::Mat img = grey;
    Real scale = 1;
    if (level == 1) {
      if (grey.cols > 2048 || grey.rows > 2048) break;
      cv::resize(grey, img, cv::Size(), 2, 2, cv::INTER_LINEAR);
      scale = 2;
    }
    const dlib::cv_image<unsigned char> view(img);
    std::vector<dlib::rect_detection> found;
    impl_->detector(view, found, 0.0);
    // dlib reports landmarks as whole pixels: run the predictor on a 2x enlargement for half-pixel
    // steps (the quantisation alone moved a landmark by up to 0.5 px between frames)
    cv::Mat fine;
    cv::resize(img, fine, cv::Size(), 2, 2, cv::INTER_LINEAR);
    const dlib::cv_image<unsigned char> fine_view(fine);
    for (const dlib::rect_detection& d : found) {
      const dlib::rectangle r2(2 * d.rect.left(), 2 * d.rect.top(), 2 * d.rect.right() + 1, 2 * d.rect.bottom() + 1);
      FaceLandmarks f = shape_of(impl_->predictor(fine_view, r2), r2, d.detection_confidence, 2 * scale);
      // pixel centre i of an image enlarged k times lies at (i + 1/2) / k - 1/2 of the original
      f.points.array() += 0.5 / (2 * scale) - 0.5;
      f.box = Eigen::Vector4d(d.rect.left(), d.rect.top(), static_cast<Real>(d.rect.width()), static_cast<Real>(d.rect.height())) / scale;
      out.push_back(std::move(f));
    }
  }
  std::sort(out.begin(), out.end(), [](const FaceLandmarks& a, const FaceLandmarks& b) { return a.score > b.score; });
  return out;
}

bool LandmarkDetector::detect(const cv::Mat& grey, FaceLandmarks* out, const Eigen::Vector4d* near) const {
  for (FaceLandmarks& f : detect_all(grey)) {
    if (near && box_overlap(f.box, *near) < 1.0 / 3) continue;
    *out = std::move(f);
    return true;
  }
  return false;
}

FaceLandmarks LandmarkDetector::fit(const cv::Mat& grey, const Eigen::Vector4d& box) const {
  cv::Mat fine;
  cv::resize(grey, fine, cv::Size(), 2, 2, cv::INTER_LINEAR);
  const dlib::cv_image<unsigned char> view(fine);
  const dlib::rectangle r(std::lround(2 * box[0]), std::lround(2 * box[1]), std::lround(2 * (box[0] + box[2]) - 1),
                          std::lround(2 * (box[1] + box[3]) - 1));
  FaceLandmarks f = shape_of(impl_->predictor(view, r), r, 0.0, 2.0);
  f.points.array() -= 0.25;
  f.box = box;
  return f;
}

const std::vector<LandmarkContour>& landmark_contours() {
  static const std::vector<LandmarkContour> defs = {
      {"jaw", false, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16}},
      {"brow_right", false, {17, 18, 19, 20, 21}},
      {"brow_left", false, {22, 23, 24, 25, 26}},
      {"nose_bridge", false, {27, 28, 29, 30}},
      {"nose_base", false, {31, 32, 33, 34, 35}},
      {"eye_right", true, {36, 37, 38, 39, 40, 41}},
      {"eye_left", true, {42, 43, 44, 45, 46, 47}},
      {"lips", true, {48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59}},
      {"mouth", true, {60, 61, 62, 63, 64, 65, 66, 67}},
  };
  return defs;
}

std::vector<FeatureContour> contours_from_landmarks(const Matrix2X& points) {
  std::vector<FeatureContour> out;
  if (points.cols() != kLandmarkCount) return out;
  for (const LandmarkContour& d : landmark_contours()) {
    FeatureContour c;
    c.name = d.name;
    c.closed = d.closed;
    c.points.resize(2, static_cast<Index>(d.ids.size()));
    for (std::size_t k = 0; k < d.ids.size(); ++k) c.points.col(static_cast<Index>(k)) = points.col(d.ids[k]);
    out.push_back(std::move(c));
  }
  return out;
}

Real interocular_distance(const Matrix2X& points) {
  return points.cols() == kLandmarkCount ? (points.col(45) - points.col(36)).norm() : 0.0;
}

Real box_overlap(const Eigen::Vector4d& a, const Eigen::Vector4d& b) {
  const Real w = std::min(a[0] + a[2], b[0] + b[2]) - std::max(a[0], b[0]);
  const Real h = std::min(a[1] + a[3], b[1] + b[3]) - std::max(a[1], b[1]);
  const Real smaller = std::min(a[2] * a[3], b[2] * b[3]);
  if (w <= 0 || h <= 0 || smaller <= 0) return 0;
  return w * h / smaller;
}

}  // namespace physface
