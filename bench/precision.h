#pragma once
// float against double, measured: one RK2 midpoint solver over a model's springs, written once as a
// template and compiled for float and for double (structure of arrays, two passes: a vectorisable
// per-spring pass gathering positions, then a per-node pass gathering the spring forces; AVX-512,
// AVX2 or baseline code picked at run time by target_clones). Springs, damping and masses only.
// Compiled into the bench only.
#include <memory>

#include "physface/model/face_model.h"

namespace physface {

class PrecisionRk2 {
 public:
  virtual ~PrecisionRk2() = default;
  virtual void step(double dt) = 0;
  virtual Matrix3X positions() const = 0;
  virtual const char* precision() const = 0;
};

/// The solver in float (single = true) or double, starting at x0 (3 x n_nodes) at rest.
std::unique_ptr<PrecisionRk2> make_precision_rk2(const FaceModel& model, const Matrix3X& x0, bool single);

/// Largest spurious strain |(|r| - l)| / l over the springs at the rest lattice when positions and
/// rest lengths are rounded to float (0 in double up to ~1e-16).
double float_rest_strain_noise(const FaceModel& model);

}  // namespace physface
