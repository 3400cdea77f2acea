#include "precision.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace physface {

namespace {

#define PHYSFACE_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#define PHYSFACE_ALWAYS_INLINE inline __attribute__((always_inline))

// per spring: s = tension / length, force vector s * r (r from end i to end j)
template <class T>
PHYSFACE_ALWAYS_INLINE void spring_pass_t(int ns, const int* __restrict si, const int* __restrict sj,
                                          const T* __restrict rest, const T* __restrict alpha, const T* __restrict beta,
                                          const T* __restrict knee, const T* __restrict x, const T* __restrict y,
                                          const T* __restrict z, T* __restrict fx, T* __restrict fy, T* __restrict fz) {
  for (int k = 0; k < ns; ++k) {
    const T dx = x[sj[k]] - x[si[k]], dy = y[sj[k]] - y[si[k]], dz = z[sj[k]] - z[si[k]];
    const T len = std::sqrt(dx * dx + dy * dy + dz * dz);
    const T e = len - rest[k], over = e - knee[k];
    const T t = over > T(0) ? alpha[k] * knee[k] + beta[k] * over : alpha[k] * e;
    const T s = t / std::max(len, T(1e-30));
    fx[k] = s * dx, fy[k] = s * dy, fz[k] = s * dz;
  }
}

// per node: the signed sum of its springs' forces, then a = (f - gamma v) / m
template <class T>
PHYSFACE_ALWAYS_INLINE void node_pass_t(int n, const int* __restrict start, const int* __restrict spring,
                                        const T* __restrict sign, const T* __restrict fx, const T* __restrict fy,
                                        const T* __restrict fz, const T* __restrict inv_m, const T* __restrict gamma,
                                        const T* __restrict vx, const T* __restrict vy, const T* __restrict vz,
                                        T* __restrict ax, T* __restrict ay, T* __restrict az) {
  for (int v = 0; v < n; ++v) {
    T gx = 0, gy = 0, gz = 0;
    for (int c = start[v]; c < start[v + 1]; ++c) {
      const int k = spring[c];
      gx += sign[c] * fx[k], gy += sign[c] * fy[k], gz += sign[c] * fz[k];
    }
    ax[v] = inv_m[v] * (gx - gamma[v] * vx[v]);
    ay[v] = inv_m[v] * (gy - gamma[v] * vy[v]);
    az[v] = inv_m[v] * (gz - gamma[v] * vz[v]);
  }
}

// out = a + h * b over n entries
template <class T>
PHYSFACE_ALWAYS_INLINE void axpy_t(int n, T h, const T* __restrict a, const T* __restrict b, T* __restrict out) {
  for (int k = 0; k < n; ++k) out[k] = a[k] + h * b[k];
}

#define PHYSFACE_INSTANCE(T)                                                                                       \
  PHYSFACE_CLONES void spring_pass(int ns, const int* si, const int* sj, const T* rest, const T* alpha,           \
                                   const T* beta, const T* knee, const T* x, const T* y, const T* z, T* fx, T* fy, \
                                   T* fz) {                                                                        \
    spring_pass_t<T>(ns, si, sj, rest, alpha, beta, knee, x, y, z, fx, fy, fz);                                    \
  }                                                                                                                \
  PHYSFACE_CLONES void node_pass(int n, const int* start, const int* spring, const T* sign, const T* fx,          \
                                 const T* fy, const T* fz, const T* inv_m, const T* gamma, const T* vx,           \
                                 const T* vy, const T* vz, T* ax, T* ay, T* az) {                                 \
    node_pass_t<T>(n, start, spring, sign, fx, fy, fz, inv_m, gamma, vx, vy, vz, ax, ay, az);                     \
  }                                                                                                                \
  PHYSFACE_CLONES void axpy(int n, T h, const T* a, const T* b, T* out) { axpy_t<T>(n, h, a, b, out); }
PHYSFACE_INSTANCE(float)
PHYSFACE_INSTANCE(double)
#undef PHYSFACE_INSTANCE

template <class T>
class Solver final : public PrecisionRk2 {
 public:
  Solver(const FaceModel& m, const Matrix3X& x0) : n_(static_cast<int>(m.n_nodes)), ns_(static_cast<int>(m.n_springs)) {
    for (int c = 0; c < 3; ++c) {
      x_[c].resize(n_), v_[c].assign(n_, T(0)), xm_[c].resize(n_), vm_[c].resize(n_), a_[c].resize(n_);
      f_[c].resize(ns_);
      for (int v = 0; v < n_; ++v) x_[c][v] = static_cast<T>(x0(c, v));
    }
    for (int v = 0; v < n_; ++v) inv_m_.push_back(static_cast<T>(m.node_inv_mass[v])), gamma_.push_back(static_cast<T>(m.node_damping[v]));
    std::vector<int> count(n_ + 1, 0);
    for (int k = 0; k < ns_; ++k) {
      si_.push_back(static_cast<int>(m.spring_i[k])), sj_.push_back(static_cast<int>(m.spring_j[k]));
      rest_.push_back(static_cast<T>(m.spring_rest[k])), alpha_.push_back(static_cast<T>(m.spring_alpha[k]));
      beta_.push_back(static_cast<T>(m.spring_beta[k])), knee_.push_back(static_cast<T>(m.spring_knee[k]));
      ++count[si_[k] + 1], ++count[sj_[k] + 1];
    }
    for (int v = 0; v < n_; ++v) count[v + 1] += count[v];
    start_ = count;
    spring_.resize(2 * ns_), sign_.resize(2 * ns_);
    for (int k = 0; k < ns_; ++k) {
      spring_[count[si_[k]]] = k, sign_[count[si_[k]]++] = T(1);   // i is pulled along +r
      spring_[count[sj_[k]]] = k, sign_[count[sj_[k]]++] = T(-1);
    }
  }
  void step(double dt) override {
    const T h = static_cast<T>(dt), half = static_cast<T>(0.5 * dt);
    accel(x_, v_);
    for (int c = 0; c < 3; ++c) {
      axpy(n_, half, x_[c].data(), v_[c].data(), xm_[c].data());
      axpy(n_, half, v_[c].data(), a_[c].data(), vm_[c].data());
    }
    accel(xm_, vm_);
    for (int c = 0; c < 3; ++c) {
      axpy(n_, h, x_[c].data(), vm_[c].data(), x_[c].data());
      axpy(n_, h, v_[c].data(), a_[c].data(), v_[c].data());
    }
  }
  Matrix3X positions() const override {
    Matrix3X x(3, n_);
    for (int c = 0; c < 3; ++c)
      for (int v = 0; v < n_; ++v) x(c, v) = static_cast<Real>(x_[c][v]);
    return x;
  }
  const char* precision() const override { return sizeof(T) == 4 ? "float" : "double"; }

 private:
  using Field = std::vector<T>[3];
  void accel(const Field& x, const Field& v) {
    spring_pass(ns_, si_.data(), sj_.data(), rest_.data(), alpha_.data(), beta_.data(), knee_.data(), x[0].data(),
                x[1].data(), x[2].data(), f_[0].data(), f_[1].data(), f_[2].data());
    node_pass(n_, start_.data(), spring_.data(), sign_.data(), f_[0].data(), f_[1].data(), f_[2].data(), inv_m_.data(),
              gamma_.data(), v[0].data(), v[1].data(), v[2].data(), a_[0].data(), a_[1].data(), a_[2].data());
  }
  int n_, ns_;
  std::vector<T> x_[3], v_[3], xm_[3], vm_[3], a_[3], f_[3];
  std::vector<T> inv_m_, gamma_, rest_, alpha_, beta_, knee_, sign_;
  std::vector<int> si_, sj_, start_, spring_;
};

}  // namespace

std::unique_ptr<PrecisionRk2> make_precision_rk2(const FaceModel& model, const Matrix3X& x0, bool single) {
  if (single) return std::make_unique<Solver<float>>(model, x0);
  return std::make_unique<Solver<double>>(model, x0);
}

double float_rest_strain_noise(const FaceModel& m) {
  double worst = 0;
  for (Index k = 0; k < m.n_springs; ++k) {
    float d2 = 0;
    for (int c = 0; c < 3; ++c) {
      const float d = static_cast<float>(m.node_rest(c, m.spring_j[k])) - static_cast<float>(m.node_rest(c, m.spring_i[k]));
      d2 += d * d;
    }
    const double rest = m.spring_rest[k];
    if (rest > 0) worst = std::max(worst, std::abs(static_cast<double>(std::sqrt(d2) - static_cast<float>(rest))) / rest);
  }
  return worst;
}

}  // namespace physface
