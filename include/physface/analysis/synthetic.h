#pragma once
// Synthetic ground truth for the facial analysis of T&W90 §6.5: dark "make-up" painted on the face
// model (lips, eyebrows, nasolabial furrows, hairline, as on the paper's subject, plus a nose-tip
// and a chin-boss mark), the outlines of the painted regions (where the image edges are), image
// degradation (blur, noise), small head motion, and the accuracy metrics of the analysis tests.
//
// Geometry only (core + OpenCV): the renderer, the camera and the settled states live in the app
// layer (src/app/analysis_*.cpp), which evaluates these outlines on deformed surfaces and projects them.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "physface/core/status.h"
#include "physface/core/types.h"

namespace cv {
class Mat;
}

namespace physface {

using Matrix2X = Eigen::Matrix<Real, 2, Eigen::Dynamic>;

/// One painted region of the face: a set of surface vertices and a paint colour. The paint ends
/// `edge_fraction` of the way along every mesh edge from a painted to an unpainted vertex, so the
/// region's outline (and the image edge) runs through those points.
struct MakeupRegion {
  std::string name;             // the feature contour that tracks it: "lips", "brow_left", ...
  std::vector<Index> vertices;  // painted surface vertex ids
  Vec3 colour = Vec3(0.1, 0.08, 0.06);  // RGB 0..1 (replaces the skin's diffuse colour)
  Real edge_fraction = 0.5;     // in (0, 1): where the paint ends along an edge, from the painted end
};

/// The make-up of the default face (MediaPipe canonical mesh, 468 vertices; ids = OBJ `v` order):
/// hairline (forehead top and temples, an open outline), brow_right, brow_left, nasolabial_right,
/// nasolabial_left, nose_tip, lips (both lips in one region: its outline is closed around the
/// mouth), chin (a mark on the chin boss). Left/right are the subject's (left = +x).
std::vector<MakeupRegion> mediapipe_makeup_regions();

/// One point of a region outline: on the mesh edge from `inside` (painted) to `outside`, at
/// fraction t from `inside`. With `third` >= 0 it is a point inside a triangle instead (a landmark
/// on the surface): (1 - t - s) x_inside + t x_outside + s x_third.
struct OutlinePoint {
  Index inside = -1;
  Index outside = -1;
  Real t = 0.5;
  Index third = -1;
  Real s = 0;
};

/// The outline of one region, ordered along the curve: a closed loop, or an open chain whose ends
/// lie on boundary edges of the mesh (e.g. the hairline ending at the rim of the face mask).
struct RegionOutline {
  std::string name;
  Index region = -1;  // index into the regions
  bool closed = true;
  std::vector<OutlinePoint> points;
};

/// The outlines of `regions` on a triangle mesh (3 x m vertex ids over n_vertices vertices). Fails
/// when a vertex id is out of range or painted twice, when two regions touch (a triangle with
/// vertices of two regions: keep an unpainted vertex between them), when an edge fraction is not in
/// (0, 1), or when a region's boundary is not one simple curve (no region, several loops, branches).
Status makeup_outlines(const Matrix3Xi& triangles, Index n_vertices, const std::vector<MakeupRegion>& regions,
                       std::vector<RegionOutline>* outlines);

/// The outline points at surface positions `x` (3 x n_vertices): (3 x points).
Matrix3X outline_positions(const RegionOutline& outline, const Matrix3X& x);

/// A refinement of the surface for rendering the paint with a sharp edge: every triangle the
/// outline crosses is cut along it, with a thin transition strip (width 2 * strip of the edge) so
/// the refined mesh stays conforming (no seams, the same boundary loops). Vertex k of the refined
/// mesh sits at (1 - w_k) x[a_k] + w_k x[b_k] of the original positions x.
struct PaintedSurface {
  std::vector<Index> from_a, from_b;  // (n_refined) the two original vertices of each refined vertex
  std::vector<Real> weight;           // (n_refined) w_k (0 for an original vertex)
  Matrix3Xi triangles;                // (3 x m') counter-clockwise as the input
  Matrix3X colours;                   // (3 x n_refined) RGB 0..1
  Index n_vertices() const { return static_cast<Index>(weight.size()); }
};

/// Builds the refined, painted surface (checks as makeup_outlines). `skin` colours unpainted vertices.
Status paint_surface(const Matrix3Xi& triangles, Index n_vertices, const std::vector<MakeupRegion>& regions,
                     const Vec3& skin, PaintedSurface* out, Real strip = 0.02);

/// Positions of the refined vertices for original positions `x` (3 x n): *out is (3 x n_refined).
void painted_positions(const PaintedSurface& surface, const Matrix3X& x, Matrix3X* out);

/// Rigid in-plane head motion of a synthetic sequence: image translation (pixels) and rotation
/// (degrees, counter-clockwise on screen) about `centre` (pixels).
struct HeadPose {
  Real tx = 0, ty = 0, roll_deg = 0;
  Real scale = 1;  // zoom about the centre
};
/// x' = scale R(roll) (x - centre) + centre + t for image points (2 x n), in place.
void apply_head_pose(const HeadPose& pose, const Eigen::Vector2d& centre, Matrix2X* points);

/// A smooth head path for frame k of n: translation up to `max_translation` px and rotation up to
/// `max_rotation_deg`, zero at frame 0 (the calibration frame), reaching the maxima mid-sequence.
HeadPose head_path(int k, int n, Real max_translation, Real max_rotation_deg);

/// Blurs an 8-bit image (Gaussian of width blur_sigma px, 0 = none) then adds Gaussian noise of
/// noise_sigma grey levels (0 = none), rounding and clamping to 0..255. `seed` makes it repeatable.
void degrade_image(cv::Mat* image, Real blur_sigma, Real noise_sigma, unsigned seed);

/// Root-mean-square difference of two equally long series.
Real rms_error(const std::vector<Real>& estimate, const std::vector<Real>& truth);
/// Pearson correlation; NaN when either series is constant (no variation to correlate).
Real pearson_r(const std::vector<Real>& a, const std::vector<Real>& b);

}  // namespace physface
