#include <gtest/gtest.h>

#include <cmath>

#include "physface/render/camera.h"

namespace physface {
namespace {

TEST(Camera, FrontalPresetLooksAlongMinusZAtTheFace) {
  Status status;
  const Camera camera = camera_preset("frontal", Vec3(0, 1, 2), 18.0, &status);
  ASSERT_TRUE(status.ok) << status.message;
  const Vec3 eye = camera.eye();
  EXPECT_NEAR(eye.x(), 0.0, 1e-12);
  EXPECT_NEAR(eye.y(), 1.0, 1e-12);
  EXPECT_GT(eye.z(), 2.0 + 18.0);  // well outside the face
  std::string why;
  EXPECT_TRUE(camera.is_valid(&why)) << why;
  // the target is the image centre; +x (subject's left) appears on the image's right, +y up
  const Eigen::Vector2d centre = project_to_pixel(camera, 200, 100, camera.target);
  EXPECT_NEAR(centre.x(), 100.0, 1e-9);
  EXPECT_NEAR(centre.y(), 50.0, 1e-9);
  EXPECT_GT(project_to_pixel(camera, 200, 100, camera.target + Vec3::UnitX()).x(), 100.0);
  EXPECT_LT(project_to_pixel(camera, 200, 100, camera.target + Vec3::UnitY()).y(), 50.0);
}

TEST(Camera, PresetFramesTheFaceInsideTheFieldOfView) {
  Status status;
  const Camera camera = camera_preset("frontal", Vec3::Zero(), 10.0, &status);
  const Eigen::Vector2d top = project_to_pixel(camera, 100, 100, Vec3(0, 5, 0));
  EXPECT_GT(top.y(), 0.0);
  EXPECT_LT(top.y(), 20.0);
}

TEST(Camera, ObliquePresetTurnsAboutAThirdOfTheWayToProfile) {
  Status status;
  const Camera camera = camera_preset("oblique", Vec3::Zero(), 18.0, &status);
  ASSERT_TRUE(status.ok);
  EXPECT_GE(camera.azimuth_deg, 30.0);
  EXPECT_LE(camera.azimuth_deg, 35.0);
  EXPECT_GT(camera.elevation_deg, 0.0);
  EXPECT_LT(camera.elevation_deg, 15.0);
  EXPECT_GT(camera.eye().x(), 0.0);
}

TEST(Camera, ParsesAzimuthElevationPairs) {
  Status status;
  const Camera camera = camera_preset(" -20.5, 10 ", Vec3::Zero(), 18.0, &status);
  ASSERT_TRUE(status.ok) << status.message;
  EXPECT_DOUBLE_EQ(camera.azimuth_deg, -20.5);
  EXPECT_DOUBLE_EQ(camera.elevation_deg, 10.0);
  camera_preset("0,95", Vec3::Zero(), 18.0, &status);
  EXPECT_FALSE(status.ok);
  EXPECT_NE(status.message.find("elevation"), std::string::npos) << status.message;
}

TEST(Camera, UnknownViewListsTheValidOnes) {
  Status status;
  camera_preset("sideways", Vec3::Zero(), 18.0, &status);
  EXPECT_FALSE(status.ok);
  EXPECT_NE(status.message.find("sideways"), std::string::npos);
  EXPECT_NE(status.message.find("frontal"), std::string::npos);
  EXPECT_NE(status.message.find("oblique"), std::string::npos);
  EXPECT_NE(status.message.find("AZ,EL"), std::string::npos);
  camera_preset("10,", Vec3::Zero(), 18.0, &status);
  EXPECT_FALSE(status.ok);
}

TEST(Camera, ValidationNamesTheBadField) {
  Camera camera;
  std::string why;
  camera.distance = -1;
  EXPECT_FALSE(camera.is_valid(&why));
  EXPECT_NE(why.find("distance"), std::string::npos);
  camera = Camera{};
  camera.fov_deg = 0.5;
  EXPECT_FALSE(camera.is_valid(&why));
  EXPECT_NE(why.find("field of view"), std::string::npos);
}

TEST(Camera, PointsBehindTheEyeDoNotProject) {
  const Camera camera;  // eye at +40 z looking at the origin
  const Eigen::Vector2d p = project_to_pixel(camera, 64, 64, Vec3(0, 0, 100));
  EXPECT_TRUE(std::isnan(p.x()));
}

TEST(Camera, BoundingCentreAndSize) {
  Matrix3X points(3, 2);
  points.col(0) = Vec3(-1, 0, 2);
  points.col(1) = Vec3(3, 1, 2.5);
  Vec3 centre;
  Real size;
  bounding_centre_and_size(points, &centre, &size);
  EXPECT_TRUE(centre.isApprox(Vec3(1, 0.5, 2.25)));
  EXPECT_DOUBLE_EQ(size, 4.0);
}

}  // namespace
}  // namespace physface
