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

}  // namespace physface
