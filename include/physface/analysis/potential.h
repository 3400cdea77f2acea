#pragma once
// Image potential for deformable contours (T&W90 §6.3, §6.5).
//
// compute_potential() runs once per video frame and stores P on the pixel grid together with a
// precomputed gradient grid; value() and gradient() then sample them continuously (bilinear between
// pixels) as often as the snake iterations need. Coordinates are pixels: x = column, y = row, the
// centre of pixel (row r, column c) is at (x, y) = (c, r).
#include <string>
#include <vector>

#include <Eigen/Core>

#include "physface/core/status.h"
#include "physface/core/types.h"

namespace cv {
class Mat;
}

namespace physface {

/// How a colour (3- or 4-channel BGR) frame becomes one grey channel.
enum class GreyConversion {
  opencv,  // cv::cvtColor(BGR2GRAY): 0.299 R + 0.587 G + 0.114 B, rounded to 8 bits
  bt709,   // 0.2125 R + 0.7154 G + 0.0721 B in double precision, as skimage.color.rgb2gray
};

/// The smoothing filter G of P = -|grad(G * I)|.
enum class Smoothing {
  none,
  four_neighbour,  // T&W90 §6.5: `four_neighbour_passes` passes of the 5-point mean (pixel + its 4
                   // neighbours), replicated border
  gaussian,        // separable Gaussian of width `sigma`, kernel radius int(truncate*sigma + 0.5),
                   // replicated border: scipy.ndimage.gaussian_filter(mode='nearest'), i.e.
                   // skimage.filters.gaussian
};

/// The operator turning the smoothed image into an edge strength |grad(G * I)|.
enum class EdgeOperator {
  forward_difference,  // T&W90 §6.5: [v(i+1,j) - v(i,j), v(i,j+1) - v(i,j)], magnitude
  sobel,               // skimage.filters.sobel: sqrt((Sh^2 + Sv^2) / 2), kernels [1 0 -1] x [1 2 1]/4,
                       // mirrored border (scipy 'reflect')
};

/// How gradient() samples grad P between pixels.
enum class GradientSampling {
  interpolated_central,  // central differences of P on the grid (one-sided at the border),
                         // interpolated bilinearly: a continuous force field
  bilinear_derivative,   // the exact derivative of the bilinear interpolant of P: piecewise
                         // linear, discontinuous across pixel edges
};

/// Options of compute_potential(). Defaults are the paper's filter (T&W90 §6.5).
struct PotentialOptions {
  GreyConversion grey = GreyConversion::opencv;
  /// Grey levels are multiplied by this before filtering: 1 keeps 0..255 (the paper's p = 0.001 is
  /// meant for that), 1/255 gives skimage's 0..1 floats.
  Real intensity_scale = 1.0;
  Smoothing smoothing = Smoothing::four_neighbour;
  int four_neighbour_passes = 2;  // paper: "two applications of 4-neighbor local averaging"
  Real sigma = 1.0;               // Gaussian width in pixels (Smoothing::gaussian only)
  Real truncate = 4.0;            // Gaussian kernel radius in sigmas (scipy's default)
  EdgeOperator edge = EdgeOperator::forward_difference;
  /// The forward difference at array index (i, j) estimates the gradient at (i + 1/2, j + 1/2);
  /// true registers the edge map there so that ravines sit on the edges instead of half a pixel
  /// before them. false stores it at (i, j) as the array is printed in the paper.
  bool centre_forward_difference = true;
  /// P = -(w_line * (G*I) + w_edge * |grad(G*I)|). The paper's potential is w_line = 0, w_edge = 1;
  /// skimage's active_contour uses the same weights (its "edge map" is -P).
  Real w_line = 0.0;
  Real w_edge = 1.0;
  GradientSampling gradient_sampling = GradientSampling::interpolated_central;

  /// False (with the reason in *why) for non-finite or out-of-range values.
  bool is_valid(std::string* why) const;
};

/// A potential P(x, y) on a width x height pixel grid, sampled continuously.
class Potential {
 public:
  Potential() = default;

  bool empty() const { return width_ == 0 || height_ == 0; }
  int width() const { return width_; }
  int height() const { return height_; }

  /// P at pixel coordinates (x = column, y = row), bilinear between grid samples; coordinates
  /// outside the grid are clamped to its border.
  Real value(Real x, Real y) const;
  /// grad P = [dP/dx, dP/dy] (per pixel) at (x, y), sampled as options.gradient_sampling says; zero
  /// outside the grid, where the image says nothing.
  Eigen::Vector2d gradient(Real x, Real y) const;
  /// gradient() at every column of `points` (2 x n) into `out` (2 x n): the per-step batch the snake
  /// uses.
  void gradients(const Eigen::Ref<const Eigen::Matrix2Xd>& points, Eigen::Ref<Eigen::Matrix2Xd> out) const;

  /// Grid sample of P at array index (column i, row j); it sits at pixel coordinates
  /// (i + origin().x(), j + origin().y()).
  Real at(int i, int j) const { return value_[static_cast<std::size_t>(j) * width_ + i]; }
  /// Pixel coordinates of grid sample (0, 0): (0, 0), or (1/2, 1/2) for a centred forward
  /// difference.
  Eigen::Vector2d origin() const { return origin_; }
  /// Row-major grid of P (height x width).
  const std::vector<Real>& values() const { return value_; }

  /// Builds a potential directly from a row-major grid of P (height x width), for tests and for
  /// callers with their own filters. The gradient grid is derived as `sampling` says.
  static Potential from_grid(int width, int height, std::vector<Real> values,
                             GradientSampling sampling = GradientSampling::interpolated_central,
                             Eigen::Vector2d origin = Eigen::Vector2d::Zero());

 private:
  friend Status compute_potential(const cv::Mat&, const PotentialOptions&, Potential*);
  void finish(int width, int height, GradientSampling sampling, Eigen::Vector2d origin);

  int width_ = 0;
  int height_ = 0;
  Eigen::Vector2d origin_ = Eigen::Vector2d::Zero();
  GradientSampling sampling_ = GradientSampling::interpolated_central;
  std::vector<Real> value_;  // P, row-major
  std::vector<Real> grad_x_;  // central-difference dP/dx (interpolated_central only)
  std::vector<Real> grad_y_;  // central-difference dP/dy (interpolated_central only)
};

/// P = -(w_line * (G*I) + w_edge * |grad(G*I)|) of one frame (T&W90 §6.3, §6.5). `image` is 8-bit
/// grey (CV_8UC1), 8-bit BGR/BGRA (CV_8UC3/CV_8UC4, converted as options.grey says) or one float
/// channel (CV_32FC1/CV_64FC1). Returns an empty Potential and fills *status on bad input or options.
Potential compute_potential(const cv::Mat& image, const PotentialOptions& options,
                            Status* status = nullptr);

/// The same into an existing Potential, reusing its buffers (no allocation when the frame size is
/// unchanged: the form for a video loop). On error *out is left empty.
Status compute_potential(const cv::Mat& image, const PotentialOptions& options, Potential* out);

}  // namespace physface
