// Image potential P = -(w_line (G*I) + w_edge |grad(G*I)|), T&W90 §6.3 and §6.5.
//
// The filters run once per frame, in double precision, as plain loops over row-major arrays that
// live in the Potential itself: a video loop that passes the same Potential back reuses them and
// allocates nothing (fresh 0.5 MB buffers per frame cost more in page faults than the filtering).
// OpenCV is used only to read the cv::Mat and for cvtColor. The gradient grid is precomputed so
// that the many per-node samples of the snake iterations are a few loads and multiplies.
#include "physface/analysis/potential.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <sstream>
#include <utility>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace physface {
namespace {

bool fail(std::string* why, const std::string& message) {
  if (why) *why = message;
  return false;
}

// grey levels (times `scale`) into g (row-major, height x width)
bool load_grey(const cv::Mat& image, GreyConversion grey, Real scale, std::vector<Real>* g, std::string* why) {
  const int depth = image.depth();
  const int channels = image.channels();
  if (image.empty()) return fail(why, "compute_potential: the image is empty");
  const int w = image.cols, h = image.rows;
  g->resize(static_cast<std::size_t>(w) * h);
  Real* out = g->data();
  if (depth == CV_8U && (channels == 3 || channels == 4) && grey == GreyConversion::bt709) {
    // skimage.color.rgb2gray weights, no rounding
    for (int j = 0; j < h; ++j) {
      const unsigned char* px = image.ptr<unsigned char>(j);
      for (int i = 0; i < w; ++i, px += channels)
        *out++ = scale * (0.2125 * px[2] + 0.7154 * px[1] + 0.0721 * px[0]);
    }
    return true;
  }
  cv::Mat src = image;
  if (depth == CV_8U && (channels == 3 || channels == 4))
    cv::cvtColor(image, src, channels == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
  else if (channels != 1 || (depth != CV_8U && depth != CV_32F && depth != CV_64F)) {
    std::ostringstream s;
    s << "compute_potential: unsupported image type (depth " << depth << ", " << channels
      << " channels); expected 8-bit grey, 8-bit BGR/BGRA or one float channel";
    g->clear();
    return fail(why, s.str());
  }
  for (int j = 0; j < h; ++j) {
    if (src.depth() == CV_8U) {
      const unsigned char* px = src.ptr<unsigned char>(j);
      for (int i = 0; i < w; ++i) *out++ = scale * px[i];
    } else if (src.depth() == CV_32F) {
      const float* px = src.ptr<float>(j);
      for (int i = 0; i < w; ++i) *out++ = scale * px[i];
    } else {
      const double* px = src.ptr<double>(j);
      for (int i = 0; i < w; ++i) *out++ = scale * px[i];
    }
  }
  return true;
}

// scipy.ndimage.gaussian_filter's 1-D kernel: radius int(truncate * sigma + 0.5), normalised
std::vector<Real> gaussian_kernel(Real sigma, Real truncate) {
  const int radius = static_cast<int>(truncate * sigma + 0.5);
  std::vector<Real> k(2 * radius + 1);
  Real sum = 0.0;
  for (int i = -radius; i <= radius; ++i) sum += (k[i + radius] = std::exp(-0.5 * (i * i) / (sigma * sigma)));
  for (Real& v : k) v /= sum;
  return k;
}

// a w x h row-major buffer seen as a one-channel double image (no copy)
cv::Mat as_image(std::vector<Real>& v, int w, int h) { return cv::Mat(h, w, CV_64F, v.data()); }

// one pass of the 5-point mean (pixel + 4 neighbours), replicated border
void four_neighbour_pass(std::vector<Real>& in, int w, int h, std::vector<Real>* out) {
  out->resize(in.size());
  const cv::Mat cross = (cv::Mat_<double>(3, 3) << 0, 0.2, 0, 0.2, 0.2, 0.2, 0, 0.2, 0);
  cv::Mat dst = as_image(*out, w, h);
  cv::filter2D(as_image(in, w, h), dst, CV_64F, cross, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
}

// separable Gaussian, replicated border (scipy mode 'nearest'), in place (tmp: scratch)
void gaussian_blur(std::vector<Real>* in, int w, int h, const std::vector<Real>& k, std::vector<Real>* tmp) {
  tmp->resize(in->size());
  const cv::Mat kernel(static_cast<int>(k.size()), 1, CV_64F, const_cast<Real*>(k.data()));
  cv::Mat dst = as_image(*tmp, w, h);
  cv::sepFilter2D(as_image(*in, w, h), dst, CV_64F, kernel, kernel, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
  in->swap(*tmp);
}

// |grad v| into e: the forward difference of §6.5 (zero past the last row/column), or skimage's
// Sobel sqrt((Sh^2 + Sv^2) / 2) with kernels [1 0 -1] x [1 2 1]/4 (its mirrored border equals a
// replicated one for a 3 x 3 kernel)
void edge_magnitude(std::vector<Real>& v, int w, int h, EdgeOperator op, std::vector<Real>* e) {
  e->resize(v.size());
  if (op == EdgeOperator::sobel) {
    // skimage's kernels by OpenCV's separable filter: Sh = [1 0 -1]^T (down the rows) x [1 2 1]/4
    // (along them), Sv the transpose
    const cv::Mat smooth = (cv::Mat_<double>(3, 1) << 0.25, 0.5, 0.25), diff = (cv::Mat_<double>(3, 1) << 1, 0, -1);
    cv::Mat sh, sv;
    const cv::Mat src = as_image(v, w, h);
    cv::sepFilter2D(src, sh, CV_64F, smooth, diff, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
    cv::sepFilter2D(src, sv, CV_64F, diff, smooth, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
    for (int j = 0; j < h; ++j) {
      const double* a = sh.ptr<double>(j);
      const double* b = sv.ptr<double>(j);
      Real* o = e->data() + static_cast<std::size_t>(j) * w;
      for (int i = 0; i < w; ++i) o[i] = std::sqrt(0.5 * (a[i] * a[i] + b[i] * b[i]));
    }
    return;
  }
  // the paper's forward difference (zero past the last row and column)
  for (int j = 0; j < h; ++j) {
    const Real* row = v.data() + static_cast<std::size_t>(j) * w;
    const Real* down = v.data() + static_cast<std::size_t>(std::min(j + 1, h - 1)) * w;
    Real* o = e->data() + static_cast<std::size_t>(j) * w;
    for (int i = 0; i < w; ++i) {
      const int ir = i + 1 < w ? i + 1 : w - 1;
      const Real gx = row[ir] - row[i];
      const Real gy = down[i] - row[i];
      o[i] = std::sqrt(gx * gx + gy * gy);
    }
  }
}

struct Cell {
  int i0, i1, j0, j1;
  Real t, s;  // fractions along x and y within the cell
};

// the grid cell holding grid coordinate (u, v), clamped to the grid
Cell locate(int width, int height, Real u, Real v) {
  u = std::clamp(u, Real(0), Real(width - 1));
  v = std::clamp(v, Real(0), Real(height - 1));
  Cell c{};
  c.i0 = std::min(static_cast<int>(u), std::max(width - 2, 0));
  c.j0 = std::min(static_cast<int>(v), std::max(height - 2, 0));
  c.i1 = std::min(c.i0 + 1, width - 1);
  c.j1 = std::min(c.j0 + 1, height - 1);
  c.t = u - c.i0;
  c.s = v - c.j0;
  return c;
}

Real bilinear(const std::vector<Real>& g, int width, const Cell& c) {
  const Real* r0 = g.data() + static_cast<std::size_t>(c.j0) * width;
  const Real* r1 = g.data() + static_cast<std::size_t>(c.j1) * width;
  const Real top = r0[c.i0] + c.t * (r0[c.i1] - r0[c.i0]);
  const Real bottom = r1[c.i0] + c.t * (r1[c.i1] - r1[c.i0]);
  return top + c.s * (bottom - top);
}

}  // namespace

bool PotentialOptions::is_valid(std::string* why) const {
  if (!std::isfinite(intensity_scale) || intensity_scale <= 0)
    return fail(why, "PotentialOptions.intensity_scale must be finite and > 0");
  if (!std::isfinite(w_line) || !std::isfinite(w_edge))
    return fail(why, "PotentialOptions.w_line and w_edge must be finite");
  if (smoothing == Smoothing::four_neighbour && (four_neighbour_passes < 0 || four_neighbour_passes > 100))
    return fail(why, "PotentialOptions.four_neighbour_passes must be in [0, 100]");
  if (smoothing == Smoothing::gaussian) {
    if (!std::isfinite(sigma) || sigma <= 0)
      return fail(why, "PotentialOptions.sigma must be finite and > 0 for Gaussian smoothing");
    if (!std::isfinite(truncate) || truncate <= 0)
      return fail(why, "PotentialOptions.truncate must be finite and > 0");
    if (truncate * sigma > 1000)
      return fail(why, "PotentialOptions: Gaussian kernel radius truncate*sigma exceeds 1000 px");
  }
  return true;
}

Real Potential::value(Real x, Real y) const {
  if (empty()) return 0.0;
  const Cell c = locate(width_, height_, x - origin_.x(), y - origin_.y());
  return bilinear(value_, width_, c);
}

void Potential::gradients(const Eigen::Ref<const Eigen::Matrix2Xd>& points, Eigen::Ref<Eigen::Matrix2Xd> out) const {
  for (Eigen::Index k = 0; k < points.cols(); ++k) out.col(k) = gradient(points(0, k), points(1, k));
}

Eigen::Vector2d Potential::gradient(Real x, Real y) const {
  if (empty()) return Eigen::Vector2d::Zero();
  const Real u = x - origin_.x();
  const Real v = y - origin_.y();
  if (!(u >= 0 && v >= 0 && u <= width_ - 1 && v <= height_ - 1)) return Eigen::Vector2d::Zero();
  const Cell c = locate(width_, height_, u, v);
  if (sampling_ == GradientSampling::interpolated_central)
    return {bilinear(grad_x_, width_, c), bilinear(grad_y_, width_, c)};
  // derivative of the bilinear interpolant within the cell
  const Real* r0 = value_.data() + static_cast<std::size_t>(c.j0) * width_;
  const Real* r1 = value_.data() + static_cast<std::size_t>(c.j1) * width_;
  const Real dx = (1 - c.s) * (r0[c.i1] - r0[c.i0]) + c.s * (r1[c.i1] - r1[c.i0]);
  const Real dy = (1 - c.t) * (r1[c.i0] - r0[c.i0]) + c.t * (r1[c.i1] - r0[c.i1]);
  return {dx, dy};
}

Potential Potential::from_grid(int width, int height, std::vector<Real> values,
                               GradientSampling sampling, Eigen::Vector2d origin) {
  Potential p;
  if (width <= 0 || height <= 0 || values.size() != static_cast<std::size_t>(width) * height) return p;
  p.value_ = std::move(values);
  p.finish(width, height, sampling, origin);
  return p;
}

void Potential::finish(int width, int height, GradientSampling sampling, Eigen::Vector2d origin) {
  width_ = width;
  height_ = height;
  origin_ = origin;
  sampling_ = sampling;
  if (sampling != GradientSampling::interpolated_central) {
    grad_x_.clear();
    grad_y_.clear();
    return;
  }
  // central differences, one-sided on the border rows and columns
  grad_x_.resize(value_.size());
  grad_y_.resize(value_.size());
  for (int j = 0; j < height; ++j) {
    const Real* row = value_.data() + static_cast<std::size_t>(j) * width;
    const int jl = std::max(j - 1, 0), jr = std::min(j + 1, height - 1);
    const Real* up = value_.data() + static_cast<std::size_t>(jl) * width;
    const Real* down = value_.data() + static_cast<std::size_t>(jr) * width;
    Real* gx = grad_x_.data() + static_cast<std::size_t>(j) * width;
    Real* gy = grad_y_.data() + static_cast<std::size_t>(j) * width;
    for (int i = 0; i < width; ++i) {
      const int il = std::max(i - 1, 0), ir = std::min(i + 1, width - 1);
      gx[i] = ir > il ? (row[ir] - row[il]) / (ir - il) : 0.0;
      gy[i] = jr > jl ? (down[i] - up[i]) / (jr - jl) : 0.0;
    }
  }
}

Status compute_potential(const cv::Mat& image, const PotentialOptions& options, Potential* out) {
  if (!out) return Status::error("compute_potential: no output Potential given");
  out->width_ = out->height_ = 0;  // empty on every error path; the buffers keep their capacity
  std::string why;
  if (!options.is_valid(&why)) return Status::error(why);
  try {
    // the gradient buffers of *out serve as scratch until finish() fills them
    std::vector<Real>& v = out->grad_x_;
    std::vector<Real>& tmp = out->grad_y_;
    if (!load_grey(image, options.grey, options.intensity_scale, &v, &why)) return Status::error(why);
    const int w = image.cols, h = image.rows;

    // G * I
    if (options.smoothing == Smoothing::four_neighbour) {
      for (int pass = 0; pass < options.four_neighbour_passes; ++pass) {
        four_neighbour_pass(v, w, h, &tmp);
        v.swap(tmp);
      }
    } else if (options.smoothing == Smoothing::gaussian) {
      gaussian_blur(&v, w, h, gaussian_kernel(options.sigma, options.truncate), &tmp);
    }

    // P = -(w_line v + w_edge |grad v|); a centred forward difference puts both terms on the
    // half-pixel grid (i + 1/2, j + 1/2)
    const bool centred = options.w_edge != 0 && options.edge == EdgeOperator::forward_difference &&
                         options.centre_forward_difference;
    std::vector<Real>& p = out->value_;
    if (options.w_edge != 0) {
      edge_magnitude(v, w, h, options.edge, &p);
      for (Real& e : p) e *= -options.w_edge;
    } else {
      p.assign(v.size(), 0.0);
    }
    if (options.w_line != 0) {
      for (int j = 0; j < h; ++j) {
        const Real* row = v.data() + static_cast<std::size_t>(j) * w;
        const Real* down = v.data() + static_cast<std::size_t>(std::min(j + 1, h - 1)) * w;
        Real* o = p.data() + static_cast<std::size_t>(j) * w;
        for (int i = 0; i < w; ++i) {
          const int ir = i + 1 < w ? i + 1 : w - 1;
          const Real line = centred ? 0.25 * (row[i] + row[ir] + down[i] + down[ir]) : row[i];
          o[i] -= options.w_line * line;
        }
      }
    }
    out->finish(w, h, options.gradient_sampling, centred ? Eigen::Vector2d(0.5, 0.5) : Eigen::Vector2d::Zero());
    return Status::success();
  } catch (const std::exception& e) {
    // OpenCV reports problems by exception; they stop at the module boundary
    *out = Potential{};
    return Status::error(std::string("compute_potential: ") + e.what());
  }
}

Potential compute_potential(const cv::Mat& image, const PotentialOptions& options, Status* status) {
  Potential p;
  const Status st = compute_potential(image, options, &p);
  if (status) *status = st;
  return p;
}

}  // namespace physface
