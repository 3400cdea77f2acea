#pragma once
// A deliberately plain RK2 (array of structs, one scalar loop, double) on the same springs, kept
// only as the baseline that `physface bench` measures physface's solver against in the same run.
// Compiled into the bench only (bench/ is not part of the physface libraries).
#include <vector>

#include "physface/model/face_model.h"

namespace physface {

class ReferenceRk2 {
 public:
  explicit ReferenceRk2(const FaceModel& model);
  /// Starts from positions x0 (3 x n_nodes), at rest.
  ReferenceRk2(const FaceModel& model, const Matrix3X& x0);
  void step(double dt);
  double checksum() const;
  /// Current positions (3 x n_nodes).
  Matrix3X positions() const;

 private:
  struct Node { double x[3], v[3], f[3], inv_m, gamma; };
  struct Spring { int i, j; double rest, alpha, beta, knee; };
  void forces(const std::vector<Node>& nodes);
  std::vector<Node> nodes_, mid_;
  std::vector<Spring> springs_;
};

}  // namespace physface
