#pragma once
// Basic numeric types shared by every module. Lengths are in the mesh's units (centimetres for the
// default face), time in seconds of simulated time, mass in the scene's mass unit (see docs/model.md).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace physface {

using Real = double;
using Index = std::int32_t;
using Vec3 = Eigen::Matrix<Real, 3, 1>;
using Matrix3X = Eigen::Matrix<Real, 3, Eigen::Dynamic>;
using Matrix3Xi = Eigen::Matrix<Index, 3, Eigen::Dynamic>;

}  // namespace physface
