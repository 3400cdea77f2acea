#include "app/face_init.h"

#include <cstdlib>
#include <filesystem>
#include <limits>
#include <sstream>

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

namespace {

// the model's relaxed face, bare skin (no make-up), as the view sees it, in 8-bit grey
Status render_bare(const World& w, const AnalysisView& v, cv::Mat* grey) {
  AnalysisRenderer renderer(w, nullptr, v, 2);
  Controls relaxed;
  relaxed.contraction.assign(static_cast<std::size_t>(w.rig.n_muscles()), 0.0);
  Image img;
  if (Status s = renderer.draw(make_rest_state(w.model), relaxed, false, 1, &img); !s) return s;
  cv::Mat rgb(img.height, img.width, CV_8UC3, img.rgb.data());
  cv::cvtColor(rgb, *grey, cv::COLOR_RGB2GRAY);
  return Status::success();
}

// 2-D barycentric coordinates of p in triangle (a, b, c): (1 - u - v) a + u b + v c
bool barycentric(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c, const Eigen::Vector2d& p,
                 Real* u, Real* v) {
  const Eigen::Vector2d e1 = b - a, e2 = c - a, q = p - a;
  const Real det = e1.x() * e2.y() - e1.y() * e2.x();
  if (std::abs(det) < 1e-12) return false;
  *u = (q.x() * e2.y() - q.y() * e2.x()) / det;
  *v = (e1.x() * q.y() - e1.y() * q.x()) / det;
  return true;
}

// the surface point under image point p: the front-most triangle containing it, else the nearest
// triangle's closest point (a landmark on the silhouette, such as the jaw's)
OutlinePoint unproject(const Matrix3Xi& tris, const Matrix3X& x, const Matrix2X& px, const Vec3& eye, const Eigen::Vector2d& p) {
  OutlinePoint best;
  Real best_depth = std::numeric_limits<Real>::infinity(), best_gap = std::numeric_limits<Real>::infinity();
  for (Index t = 0; t < tris.cols(); ++t) {
    const int i = tris(0, t), j = tris(1, t), k = tris(2, t);
    Real u, v;
    if (!barycentric(px.col(i), px.col(j), px.col(k), p, &u, &v)) continue;
    // clamp to the triangle: the gap is how far p lies outside it (px)
    Real cu = std::clamp(u, 0.0, 1.0), cv = std::clamp(v, 0.0, 1.0);
    if (cu + cv > 1) {
      const Real e = (cu + cv - 1) / 2;
      cu = std::max(0.0, cu - e);
      cv = std::max(0.0, cv - e);
    }
    const Eigen::Vector2d q = (1 - cu - cv) * px.col(i) + cu * px.col(j) + cv * px.col(k);
    const Real gap = (q - p).norm();
    const Vec3 X = (1 - cu - cv) * x.col(i) + cu * x.col(j) + cv * x.col(k);
    const Real depth = (X - eye).norm();
    const bool better = gap < best_gap - 1e-6 || (gap < best_gap + 1e-6 && depth < best_depth);
    if (!better) continue;
    best_gap = gap;
    best_depth = depth;
    best.inside = i;
    best.outside = j;
    best.third = k;
    best.t = cu;
    best.s = cv;
  }
  return best;
}

}  // namespace

Status init_from_landmarks(const World& w, const LandmarkDetector& detector, const cv::Mat& frame0, LandmarkInit* out) {
  LandmarkInit li;
  if (!detector.detect(frame0, &li.frame))
    return Status::error("--auto-init: dlib's face detector found no face in frame 0; give --contours FILE or --draw");
  li.view = default_analysis_view(w, frame0.cols, frame0.rows);
  const Eigen::Vector2d frame_centre = li.frame.points.rowwise().mean();
  // frame the model: the camera's distance sets the face's size, its target the face's place
  for (int round = 0; round < 4; ++round) {
    cv::Mat grey;
    if (Status s = render_bare(w, li.view, &grey); !s) return s;
    ++li.renders;
    if (!detector.detect(grey, &li.model))
      return Status::error("--auto-init: dlib's face detector does not find the model's own face in its rendering (" +
                           std::to_string(grey.cols) + "x" + std::to_string(grey.rows) + "); give --contours FILE or --draw");
    const Similarity2 fit = fit_similarity(li.model.points, li.frame.points);
    const Eigen::Vector2d d = frame_centre - li.model.points.rowwise().mean();
    if (std::abs(fit.scale - 1) < 0.01 && d.norm() < 0.5) break;
    if (round == 3) break;
    Camera& c = li.view.camera;
    // frontal camera: image x is world x, image y is world -y; a pixel spans this much at the target
    const Real pixel = 2 * c.distance * std::tan(c.fov_deg * 3.14159265358979323846 / 360.0) / li.view.height;
    c.target.x() -= d.x() * pixel;
    c.target.y() += d.y() * pixel;
    c.distance /= std::clamp(fit.scale, 0.2, 5.0);
  }
  const Similarity2 fit = fit_similarity(li.model.points, li.frame.points);
  li.residual_px = std::sqrt((fit.apply_to(li.model.points) - li.frame.points).colwise().squaredNorm().mean());
  // the model's landmarks on its surface
  const Matrix3X x = surface_positions(w.model, make_rest_state(w.model));
  const Matrix2X px = project_points(li.view, x);
  const Vec3 eye = li.view.camera.eye();
  for (Index i = 0; i < li.model.points.cols(); ++i)
    li.surface.push_back(unproject(w.model.surface.triangles, x, px, eye, li.model.points.col(i)));
  for (const LandmarkContour& d : landmark_contours()) {
    RegionOutline o;
    o.name = d.name;
    o.closed = d.closed;
    for (int id : d.ids) o.points.push_back(li.surface[static_cast<std::size_t>(id)]);
    li.outlines.push_back(std::move(o));
  }
  *out = std::move(li);
  return Status::success();
}

std::string outlines_key(const std::vector<RegionOutline>& outlines) {
  std::ostringstream s;
  s.precision(17);
  for (const RegionOutline& o : outlines) {
    s << o.name << (o.closed ? " closed:" : " open:");
    for (const OutlinePoint& p : o.points) s << ' ' << p.inside << ',' << p.outside << ',' << p.t << ',' << p.third << ',' << p.s;
    s << ';';
  }
  return s.str();
}

}  // namespace physface
