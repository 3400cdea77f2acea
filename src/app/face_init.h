#pragma once
// Initial contours for footage without a known camera (beyond the paper, which drew them by hand):
// OpenCV's Haar face detector (Debian's opencv-data) finds the face in the first frame, and the
// model's projected feature outlines — the template — are scaled and moved into the detected box.
// The template's place relative to a detector box is learned by running the same detector on the
// model itself, rendered with its make-up in the default analysis view, so no hand-tuned offsets
// enter. The snakes then refine the placed template on the first frame.
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/core/matx.hpp>

#include "app/analysis_model.h"
#include "physface/analysis/landmarks.h"

namespace physface {

/// Where the detector found the face, and the similarity that placed the template.
struct FaceDetection {
  cv::Rect face;           // in the frame
  cv::Rect template_face;  // in the model's rendering
  Real scale = 1;
  Eigen::Vector2d shift = Eigen::Vector2d::Zero();
  std::string cascade;     // the cascade file used
  bool aligned = false;    // the image alignment refined the box placement
  cv::Matx23f affine;      // model-image pixels -> frame pixels, as placed
};

/// The Haar cascade file: $PHYSFACE_HAAR_CASCADE, else opencv-data's frontal-face cascade. Empty
/// when none is installed.
std::string find_face_cascade();

/// Detects the largest face in `frame` (8-bit grey) and places the model's rest outlines in it.
/// Fails with a message that says what to do when the cascade is missing, no face is found in the
/// frame or in the model's rendering, or the placed contours leave the image.
Status detect_initial_contours(const World& world, const Makeup& makeup, const AnalysisView& view, const cv::Mat& frame,
                               std::vector<FeatureContour>* out, FaceDetection* detection = nullptr);

/// The landmark start for footage (dlib's detector, physface/analysis/landmarks.h): the face in
/// frame 0, a frontal view that frames the model where that face is, and the same detector's
/// landmarks on the model in that view, as surface points, so that the model's outlines and the
/// tracked contours name the same anatomical curves as the detector defines them.
struct LandmarkInit {
  FaceLandmarks frame;    // frame 0
  FaceLandmarks model;    // the model's rendering in `view`
  AnalysisView view;      // the analysis view: the model's landmarks within a few px of frame 0's
  std::vector<OutlinePoint> surface;      // (68) the model's landmarks on its surface
  std::vector<RegionOutline> outlines;    // landmark_contours() through those surface points
  Real residual_px = 0;   // RMS distance of the model's landmarks to frame 0's after the similarity
  int renders = 0;        // model renderings the framing took
};

/// Finds the face in frame 0, frames the model on it (camera distance and target, a few rounds)
/// and places the landmark outlines on the model. Fails with one line when no face is found in the
/// frame or in the model's rendering.
Status init_from_landmarks(const World& world, const LandmarkDetector& detector, const cv::Mat& frame0,
                           LandmarkInit* out);

/// A key for the response cache: the outline points on the surface (so a cache made for other
/// outlines is not reused).
std::string outlines_key(const std::vector<RegionOutline>& outlines);

}  // namespace physface
