#pragma once
// A perspective orbit camera around a target point, with the named views used in the figures.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "physface/core/status.h"
#include "physface/core/types.h"

namespace physface {

/// Orbit camera: the eye sits `distance` from `target` in the direction given by azimuth and
/// elevation, looks at the target, and keeps world +y up. Azimuth 0 and elevation 0 put the eye on
/// the +z side looking along -z (a frontal view of a face that looks toward +z).
struct Camera {
  Vec3 target = Vec3::Zero();  // point looked at, world units (cm for the default face)
  Real azimuth_deg = 0;        // degrees about +y; positive moves the eye toward +x (subject's left)
  Real elevation_deg = 0;      // degrees above the target's horizontal plane, (-89, 89)
  Real distance = 40;          // eye-to-target distance, world units, > 0
  Real fov_deg = 25;           // vertical field of view, degrees, (1, 150)

  bool is_valid(std::string* why) const;
  /// Eye position in world coordinates.
  Vec3 eye() const;
};

/// Names accepted by camera_preset besides the "AZ,EL" form.
std::vector<std::string> camera_preset_names();

/// A camera framing a face of largest extent `face_size` centred at `face_centre`.
/// `name` is "frontal" (azimuth 0, elevation 0), "oblique" (azimuth 33, elevation 8, like
/// T&W90 Fig. 6(a)) or "AZ,EL" in degrees (e.g. "-20,10"). Unknown names set *status to an
/// error listing the valid ones and return the frontal camera.
Camera camera_preset(const std::string& name, const Vec3& face_centre, Real face_size, Status* status);

/// Axis-aligned bounds of a point set (3 x n): centre and largest extent, for camera_preset.
void bounding_centre_and_size(const Matrix3X& points, Vec3* centre, Real* size);

/// World-to-eye transform (right-handed, eye looks along its -z).
Eigen::Matrix4d view_matrix(const Camera& camera);
/// OpenGL-style perspective projection for an image of aspect width/height and depth range.
Eigen::Matrix4d projection_matrix(const Camera& camera, Real aspect, Real z_near, Real z_far);
/// Pixel coordinates (x right, y down, pixel centres at +0.5) of world point p in a
/// width x height image seen by `camera`. Points behind the eye give NaN.
Eigen::Vector2d project_to_pixel(const Camera& camera, int width, int height, const Vec3& p);

}  // namespace physface
