#pragma once
// The eyeballs: rigid spheres behind the eye openings, fitted once to the rest face. The renderer
// draws them and the tissue solver keeps the lid skin outside them (issue 18: the lids slide over
// the eyeball and close over it, never through it), so both use this one fit.
#include <array>
#include <string>
#include <vector>

#include "physface/core/status.h"
#include "physface/core/types.h"

namespace physface {

struct Eyeball {
  Vec3 centre = Vec3::Zero();
  Real radius = 0;
};

/// Both eyes of a face: [0] the subject's right (-x), [1] the left.
struct EyeFit {
  std::array<Eyeball, 2> eye;
  Real iris_radius = 0;       // radius of the iris disc, measured across the eyeball surface
  Vec3 gaze = Vec3::UnitZ();  // both pupils point along it
};

/// Gap the fit keeps between every surface vertex and an eyeball at rest, as a fraction of its radius.
constexpr Real kEyeFitClearance = 0.03;

/// Fits eyeballs to a rest surface (3 x n, +y up, face toward +z) and its two closed eye contours:
/// one radius for both (0.55 x the mean eye width, so a symmetric face stays symmetric), each centre
/// on the line through its contour's centroid along the gaze, as far forward as it can go while every
/// surface vertex stays kEyeFitClearance of a radius outside the ball. Fails on an id out of range or
/// a contour of fewer than 3 points.
Status fit_eyeballs(const Matrix3X& rest_surface, const std::vector<Index>& right_ring,
                    const std::vector<Index>& left_ring, EyeFit* out);

/// The contact radius: half the fit's clearance outside the drawn ball, so no node of the rest
/// face touches it (a rest state feels no contact force) and a lid in contact stays visibly in front
/// of the ball (a triangle's chord between two contact nodes dips in by under 0.1 mm).
constexpr Real kEyeContactScale = 1.0 + 0.5 * kEyeFitClearance;

struct FaceModel;

/// Gives `model` its eyeballs and their contact with the lids: the surface nodes within 1.5 radii of
/// a centre at rest (each to its nearer ball) become contact nodes of stiffness `stiffness`
/// (0: the balls are kept for drawing, with no contact). Each ring's upper margin vertices (between
/// its two corners, the ring's widest span, on the higher side) are paired with the lower margin
/// vertex nearest across, for the lids' contact with each other. Fails if a rest node is inside a ball.
Status attach_eye_contact(const EyeFit& fit, const std::vector<Index>& right_ring, const std::vector<Index>& left_ring,
                          Real stiffness, FaceModel& model);

}  // namespace physface
