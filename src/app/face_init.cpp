#include "app/face_init.h"

#include <cstdlib>
#include <filesystem>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <opencv2/objdetect.hpp>

namespace physface {

namespace {

// the largest detection (a frame may hold background faces; the subject fills the view)
bool largest_face(cv::CascadeClassifier& cascade, const cv::Mat& grey, cv::Rect* face) {
  cv::Mat eq;
  cv::equalizeHist(grey, eq);
  std::vector<cv::Rect> found;
  const int min_side = std::max(24, std::min(grey.cols, grey.rows) / 5);
  cascade.detectMultiScale(eq, found, 1.05, 4, 0, cv::Size(min_side, min_side));
  if (found.empty()) return false;
  *face = *std::max_element(found.begin(), found.end(), [](const cv::Rect& a, const cv::Rect& b) { return a.area() < b.area(); });
  return true;
}

// ECC alignment of `model` (template) to `frame`: W maps template pixels to frame pixels. Two levels
// (half size, then full), each on Gaussian-blurred images; W is left as it was when ECC fails.
bool align_to_frame(const cv::Mat& model, const cv::Mat& frame, cv::Matx23f* W) {
  cv::Mat tf, ff;
  model.convertTo(tf, CV_32F);
  frame.convertTo(ff, CV_32F);
  cv::Matx23f w = *W;
  try {
    for (int level = 1; level >= 0; --level) {
      const double f = level == 1 ? 0.5 : 1.0;
      cv::Mat t, i;
      cv::resize(tf, t, cv::Size(), f, f, cv::INTER_AREA);
      cv::resize(ff, i, cv::Size(), f, f, cv::INTER_AREA);
      cv::GaussianBlur(t, t, cv::Size(0, 0), level == 1 ? 2.0 : 1.5);
      cv::GaussianBlur(i, i, cv::Size(0, 0), level == 1 ? 2.0 : 1.5);
      // pixel centres at integers: scaling by f maps x to f x + (f - 1) / 2; the warp's translation
      // follows (its linear part does not change with the level)
      cv::Matx23f wl = w;
      const float o = static_cast<float>((f - 1) / 2);
      wl(0, 2) = static_cast<float>(f * w(0, 2)) + o - o * (w(0, 0) + w(0, 1));
      wl(1, 2) = static_cast<float>(f * w(1, 2)) + o - o * (w(1, 0) + w(1, 1));
      cv::Mat wm(wl);
      cv::findTransformECC(t, i, wm, cv::MOTION_AFFINE,
                           cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-6), cv::noArray(), 5);
      wl = cv::Matx23f(wm);
      w = wl;
      w(0, 2) = (wl(0, 2) - o + o * (wl(0, 0) + wl(0, 1))) / static_cast<float>(f);
      w(1, 2) = (wl(1, 2) - o + o * (wl(1, 0) + wl(1, 1))) / static_cast<float>(f);
    }
  } catch (const cv::Exception&) {
    return false;
  }
  // a sane similarity-like result only: no flips, shears or scale jumps
  const float sx = std::hypot(w(0, 0), w(1, 0)), sy = std::hypot(w(0, 1), w(1, 1));
  const float s0 = std::hypot((*W)(0, 0), (*W)(1, 0));
  if (!(sx > 0.5f * s0 && sx < 2 * s0 && sy > 0.5f * s0 && sy < 2 * s0)) return false;
  if (w(0, 0) * w(1, 1) - w(0, 1) * w(1, 0) <= 0) return false;
  *W = w;
  return true;
}

Eigen::Vector2d centre_of(const cv::Rect& r) {
  // pixel centres at integers: a box of columns x .. x+w-1 is centred at x + (w-1)/2
  return {r.x + 0.5 * (r.width - 1), r.y + 0.5 * (r.height - 1)};
}

}  // namespace

std::string find_face_cascade() {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("PHYSFACE_HAAR_CASCADE"); env && *env) return env;
  for (const char* p : {"/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml",
                        "/usr/share/opencv/haarcascades/haarcascade_frontalface_default.xml",
                        "/usr/local/share/opencv4/haarcascades/haarcascade_frontalface_default.xml"}) {
    std::error_code ec;
    if (fs::exists(p, ec)) return p;
  }
  return "";
}

Status detect_initial_contours(const World& world, const Makeup& makeup, const AnalysisView& view, const cv::Mat& frame,
                               std::vector<FeatureContour>* out, FaceDetection* detection) {
  const std::string path = find_face_cascade();
  if (path.empty())
    return Status::error("--auto-init on footage needs OpenCV's Haar face cascade (Debian package opencv-data, or set "
                         "PHYSFACE_HAAR_CASCADE); else give --contours FILE or --draw");
  cv::CascadeClassifier cascade;
  if (!cascade.load(path)) return Status::error(path + ": cannot be loaded as a Haar cascade");
  FaceDetection d;
  d.cascade = path;
  if (!largest_face(cascade, frame, &d.face))
    return Status::error("--auto-init: the face detector found no face in frame 0; give --contours FILE or --draw");
  // the template: the relaxed model with its make-up, as the analysis view sees it
  const SimState rest = make_rest_state(world.model);
  AnalysisRenderer renderer(world, &makeup, view, 2);
  Controls relaxed;
  relaxed.contraction.assign(static_cast<std::size_t>(world.rig.n_muscles()), 0.0);
  cv::Mat model_grey;
  if (Status s = render_synthetic_frame(renderer, view, rest, relaxed, HeadPose{}, Eigen::Vector2d::Zero(), 0, 0, 1, &model_grey); !s)
    return s;
  if (!largest_face(cascade, model_grey, &d.template_face))
    return Status::error("--auto-init: the face detector does not find the model's own face in its rendering; give "
                         "--contours FILE or --draw");
  // scale by the box sizes, then map box centre to box centre
  d.scale = 0.5 * (static_cast<Real>(d.face.width) / d.template_face.width +
                   static_cast<Real>(d.face.height) / d.template_face.height);
  const Eigen::Vector2d ct = centre_of(d.template_face), cf = centre_of(d.face);
  d.shift = cf - d.scale * ct;
  // the detector's box is only good to about 10 % in scale: align the model's image to the frame,
  // starting from the box similarity, by ECC (OpenCV's enhanced correlation coefficient, which
  // ignores brightness and contrast), on blurred images coarse to fine for a wide capture range
  cv::Matx23f W(static_cast<float>(d.scale), 0, static_cast<float>(d.shift.x()), 0, static_cast<float>(d.scale),
                static_cast<float>(d.shift.y()));
  d.aligned = align_to_frame(model_grey, frame, &W);
  d.affine = W;
  std::vector<FeatureContour> placed = project_outlines(world, makeup, view, rest);
  for (FeatureContour& c : placed) {
    Matrix2X q(2, c.points.cols());
    for (Index i = 0; i < c.points.cols(); ++i) {
      // W maps model-image pixel centres to frame pixel centres
      const double x = c.points(0, i), y = c.points(1, i);
      q(0, i) = W(0, 0) * x + W(0, 1) * y + W(0, 2);
      q(1, i) = W(1, 0) * x + W(1, 1) * y + W(1, 2);
    }
    c.points = q;
  }
  if (Status s = validate_contours(placed, frame.cols, frame.rows); !s)
    return Status::error("--auto-init: the face found at (" + std::to_string(d.face.x) + ", " + std::to_string(d.face.y) + ") " +
                         std::to_string(d.face.width) + "x" + std::to_string(d.face.height) +
                         " puts the feature template outside the frame (" + s.message + "); give --contours FILE or --draw");
  *out = std::move(placed);
  if (detection) *detection = d;
  return Status::success();
}

}  // namespace physface
