#pragma once
// Facial landmarks on real footage (beyond the paper, whose subject wore make-up): dlib's HOG face
// detector and its 68-point shape predictor (the iBUG 300-W annotation; Debian's libdlib-data ships
// the trained model). The landmarks place the snakes on the first frame, hold them on every frame
// (FeatureTracker::set_priors) and name the same anatomical points on the model, where the same
// detector is run on the model's own rendering (src/app/face_init.cpp). Pixels only.
#include <memory>
#include <string>
#include <vector>

#include "physface/analysis/feature_tracker.h"

namespace physface {

/// The landmark points of one face: the 68 of iBUG 300-W in their order (0-16 jaw from the
/// subject's right ear to the left, 17-21 right brow, 22-26 left brow, 27-30 nose bridge, 31-35
/// nose base, 36-41 right eye, 42-47 left eye, 48-59 outer lips, 60-67 inner lips; right and left
/// are the subject's). Pixel centres at integers, x = column, y = row.
struct FaceLandmarks {
  Eigen::Vector4d box = Eigen::Vector4d::Zero();  // detector box: x, y, width, height (px)
  Real score = 0;     // detector confidence: the HOG classifier's margin (> 0 is a face)
  Matrix2X points;    // (2 x 68)
};

inline constexpr int kLandmarkCount = 68;

/// The predictor file: $PHYSFACE_DLIB_LANDMARKS, else Debian's libdlib-data path. Empty if none.
std::string find_landmark_model();

class LandmarkDetector {
 public:
  LandmarkDetector();
  ~LandmarkDetector();
  LandmarkDetector(const LandmarkDetector&) = delete;
  LandmarkDetector& operator=(const LandmarkDetector&) = delete;
  /// Loads the shape predictor (about 1 s for Debian's 99 MB model). The message names the file.
  Status load(const std::string& path);
  bool loaded() const;
  /// Every face in an 8-bit grey frame, the most confident first, with its landmarks. Faces smaller
  /// than the detector's 80 px window are looked for in a 2x enlargement when none is found.
  std::vector<FaceLandmarks> detect_all(const cv::Mat& grey) const;
  /// The most confident face; with `near`, the most confident one whose box overlaps it by at least
  /// a third (the face followed through a sequence). False when there is none.
  bool detect(const cv::Mat& grey, FaceLandmarks* out, const Eigen::Vector4d* near = nullptr) const;
  /// The landmarks inside a given box without detection (score 0): for a frame the detector misses.
  FaceLandmarks fit(const cv::Mat& grey, const Eigen::Vector4d& box) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A feature contour made of landmarks.
struct LandmarkContour {
  std::string name;
  bool closed = false;
  std::vector<int> ids;  // landmark indices in order along the contour
};

/// The contours the analysis tracks on footage: jaw, brow_right, brow_left, nose_bridge, nose_base,
/// eye_right, eye_left, lips (outer, closed), mouth (inner lip line, closed).
const std::vector<LandmarkContour>& landmark_contours();

/// Those contours through the points (2 x 68).
std::vector<FeatureContour> contours_from_landmarks(const Matrix2X& points);

/// The distance (px) between the outer eye corners (36, 45): the face's scale.
Real interocular_distance(const Matrix2X& points);

/// Intersection over the smaller box's area, 0..1.
Real box_overlap(const Eigen::Vector4d& a, const Eigen::Vector4d& b);

}  // namespace physface
