#include "physface/render/camera.h"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>

#include <Eigen/Geometry>

namespace physface {
namespace {

constexpr Real kPi = 3.14159265358979323846;
Real radians(Real deg) { return deg * kPi / 180.0; }

// preset angles: the oblique view of T&W90 Fig. 6(a) turns the face about a third of the way
// to profile and looks slightly down on it
constexpr Real kObliqueAzimuth = 33;
constexpr Real kObliqueElevation = 8;
constexpr Real kPresetFov = 25;
// the face's largest extent fills 1 / kFrameMargin of the frame height
constexpr Real kFrameMargin = 1.2;

bool parse_real(const std::string& text, Real* value) {
  const char* begin = text.c_str();
  char* end = nullptr;
  *value = std::strtod(begin, &end);
  if (end == begin) return false;
  while (*end == ' ' || *end == '\t') ++end;
  return *end == '\0' && std::isfinite(*value);
}

}  // namespace

bool Camera::is_valid(std::string* why) const {
  auto fail = [&](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  if (!target.allFinite()) return fail("camera target must be finite");
  if (!std::isfinite(azimuth_deg)) return fail("camera azimuth must be finite");
  if (!(elevation_deg > -89.0 && elevation_deg < 89.0))
    return fail("camera elevation must be in (-89, 89) degrees, got " + std::to_string(elevation_deg));
  if (!(distance > 0.0) || !std::isfinite(distance))
    return fail("camera distance must be positive, got " + std::to_string(distance));
  if (!(fov_deg > 1.0 && fov_deg < 150.0))
    return fail("camera field of view must be in (1, 150) degrees, got " + std::to_string(fov_deg));
  return true;
}

Vec3 Camera::eye() const {
  const Real az = radians(azimuth_deg), el = radians(elevation_deg);
  const Vec3 direction(std::sin(az) * std::cos(el), std::sin(el), std::cos(az) * std::cos(el));
  return target + distance * direction;
}

std::vector<std::string> camera_preset_names() { return {"frontal", "oblique"}; }

Camera camera_preset(const std::string& name, const Vec3& face_centre, Real face_size, Status* status) {
  Camera camera;
  camera.target = face_centre;
  camera.fov_deg = kPresetFov;
  const Real size = face_size > 0 ? face_size : 1.0;
  camera.distance = 0.5 * size * kFrameMargin / std::tan(0.5 * radians(kPresetFov));
  if (status) *status = Status::success();

  if (name == "frontal") return camera;
  if (name == "oblique") {
    camera.azimuth_deg = kObliqueAzimuth;
    camera.elevation_deg = kObliqueElevation;
    return camera;
  }
  // "AZ,EL" in degrees
  const auto comma = name.find(',');
  Real az = 0, el = 0;
  if (comma != std::string::npos && parse_real(name.substr(0, comma), &az) &&
      parse_real(name.substr(comma + 1), &el)) {
    if (el > -89.0 && el < 89.0) {
      camera.azimuth_deg = az;
      camera.elevation_deg = el;
      return camera;
    }
    if (status) *status = Status::error("view '" + name + "': elevation must be in (-89, 89) degrees");
    return camera;
  }
  if (status) {
    std::ostringstream message;
    message << "unknown view '" << name << "'; valid views:";
    for (const auto& preset : camera_preset_names()) message << ' ' << preset;
    message << " or AZ,EL in degrees (e.g. 30,10)";
    *status = Status::error(message.str());
  }
  return camera;
}

void bounding_centre_and_size(const Matrix3X& points, Vec3* centre, Real* size) {
  if (points.cols() == 0) {
    *centre = Vec3::Zero();
    *size = 0;
    return;
  }
  const Vec3 lo = points.rowwise().minCoeff();
  const Vec3 hi = points.rowwise().maxCoeff();
  *centre = 0.5 * (lo + hi);
  *size = (hi - lo).maxCoeff();
}

Eigen::Matrix4d view_matrix(const Camera& camera) {
  const Vec3 eye = camera.eye();
  const Vec3 forward = (camera.target - eye).normalized();
  Vec3 side = forward.cross(Vec3::UnitY());
  // looking straight up or down: any horizontal side vector will do
  if (side.squaredNorm() < 1e-12) side = Vec3::UnitX();
  side.normalize();
  const Vec3 up = side.cross(forward);
  Eigen::Matrix4d view = Eigen::Matrix4d::Identity();
  view.block<1, 3>(0, 0) = side.transpose();
  view.block<1, 3>(1, 0) = up.transpose();
  view.block<1, 3>(2, 0) = -forward.transpose();
  view(0, 3) = -side.dot(eye);
  view(1, 3) = -up.dot(eye);
  view(2, 3) = forward.dot(eye);
  return view;
}

Eigen::Matrix4d projection_matrix(const Camera& camera, Real aspect, Real z_near, Real z_far) {
  const Real f = 1.0 / std::tan(0.5 * radians(camera.fov_deg));
  Eigen::Matrix4d projection = Eigen::Matrix4d::Zero();
  projection(0, 0) = f / aspect;
  projection(1, 1) = f;
  projection(2, 2) = (z_far + z_near) / (z_near - z_far);
  projection(2, 3) = 2.0 * z_far * z_near / (z_near - z_far);
  projection(3, 2) = -1.0;
  return projection;
}

Eigen::Vector2d project_to_pixel(const Camera& camera, int width, int height, const Vec3& p) {
  const Eigen::Vector4d eye_space = view_matrix(camera) * p.homogeneous();
  if (eye_space.z() >= 0) {
    const Real nan = std::numeric_limits<Real>::quiet_NaN();
    return {nan, nan};
  }
  // near/far do not affect x and y
  const Eigen::Vector4d clip =
      projection_matrix(camera, Real(width) / Real(height), 1.0, 2.0) * eye_space;
  const Real ndc_x = clip.x() / clip.w(), ndc_y = clip.y() / clip.w();
  return {0.5 * (ndc_x + 1.0) * width, 0.5 * (1.0 - ndc_y) * height};
}

}  // namespace physface
