#pragma once
// Bullet's btSoftBody (Debian's libbullet-dev) stepping the nodes and springs of a physface model,
// as a peer baseline for `physface bench --suite peers`. Compiled only when CMake finds Bullet
// (PHYSFACE_HAVE_BULLET); bullet_available() says whether it was.
#include <memory>
#include <string>

#include "physface/model/face_model.h"

namespace physface {

/// True if this build has the Bullet baseline.
bool bullet_available();
/// Bullet's version string, or why the baseline is missing.
std::string bullet_description();

/// One btSoftBody in a btSoftRigidDynamicsWorld: a node per model node (mass 0, i.e. pinned, for
/// fixed nodes), a link per spring (linear stiffness 1), no gravity, one position-solver iteration
/// and no velocity, drift or cluster iterations, collisions off. Links are Bullet's position
/// constraints, not biphasic springs: the baseline measures the cost of stepping the same nodes
/// and links, not the same physics.
class BulletSoftBodyBaseline {
 public:
  BulletSoftBodyBaseline(const FaceModel& model, const Matrix3X& x0);
  ~BulletSoftBodyBaseline();
  BulletSoftBodyBaseline(const BulletSoftBodyBaseline&) = delete;
  BulletSoftBodyBaseline& operator=(const BulletSoftBodyBaseline&) = delete;
  void step(double dt);
  double checksum() const;  // sum of node coordinates (finite while the body is sane)
  int links() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace physface
