#include "physface/model/eyes.h"

#include <algorithm>
#include <cmath>

#include "physface/model/face_model.h"

namespace physface {
namespace {

constexpr Real kEyeRadiusPerWidth = 0.55;   // eyeball radius: half the eye width and a bit
constexpr Real kIrisRadiusPerWidth = 0.23;  // about 0.6 cm on the 2.6 cm wide canonical eye

Vec3 centroid(const Matrix3X& v, const std::vector<Index>& ids) {
  Vec3 c = Vec3::Zero();
  for (Index id : ids) c += v.col(id);
  return c / static_cast<Real>(ids.size());
}

Real widest_span(const Matrix3X& v, const std::vector<Index>& ids) {
  Real span = 0;
  for (Index a : ids)
    for (Index b : ids) span = std::max(span, (v.col(a) - v.col(b)).norm());
  return span;
}

// on the line through the ring's centroid along the gaze, as far forward as it can go (from half a
// radius in front of "one radius behind the centroid") while every surface vertex stays outside
// the ball by the clearance: the ball fills the opening snugly and never shows through the lids
Vec3 place_eyeball(const Matrix3X& v, const Vec3& ring_centroid, const Vec3& gaze, Real radius) {
  const Real clearance = radius * (1.0 + kEyeFitClearance);
  const Vec3 start = ring_centroid - gaze * (0.5 * radius);
  const Real step = 0.01 * radius;
  for (int k = 0; k <= 250; ++k) {
    const Vec3 centre = start - gaze * (step * k);
    const Real nearest = (v.colwise() - centre).colwise().norm().minCoeff();
    if (nearest >= clearance) return centre;
  }
  return start - gaze * (2.5 * radius);
}

}  // namespace

Status fit_eyeballs(const Matrix3X& rest, const std::vector<Index>& right_ring, const std::vector<Index>& left_ring,
                    EyeFit* out) {
  const Index n = static_cast<Index>(rest.cols());
  for (const auto& [ring, name] : {std::pair{&right_ring, "right eye ring"}, std::pair{&left_ring, "left eye ring"}}) {
    if (ring->size() < 3) return Status::error(std::string(name) + " needs at least 3 vertex ids");
    for (Index id : *ring)
      if (id < 0 || id >= n)
        return Status::error(std::string(name) + " has vertex id " + std::to_string(id) + " outside 0.." +
                             std::to_string(n - 1));
  }
  EyeFit fit;
  const Vec3 right = centroid(rest, right_ring), left = centroid(rest, left_ring);
  const Real width = 0.5 * (widest_span(rest, right_ring) + widest_span(rest, left_ring));
  if (!(width > 0)) return Status::error("the eye rings have no width");
  const Real radius = kEyeRadiusPerWidth * width;
  fit.iris_radius = kIrisRadiusPerWidth * width;
  fit.eye[0] = {place_eyeball(rest, right, fit.gaze, radius), radius};
  fit.eye[1] = {place_eyeball(rest, left, fit.gaze, radius), radius};
  *out = fit;
  return Status::success();
}

namespace {

// the ring's two margins between its corners (the widest span), the higher first: each upper
// interior vertex with the lower interior vertex nearest to it across the opening (in x, the
// direction corner to corner)
void pair_margins(const Matrix3X& v, const std::vector<Index>& ring, FaceModel& model) {
  const std::size_t n = ring.size();
  std::size_t a = 0, b = 1;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j)
      if ((v.col(ring[i]) - v.col(ring[j])).norm() > (v.col(ring[a]) - v.col(ring[b])).norm()) a = i, b = j;
  std::vector<Index> one, other;  // a -> b forward, and b -> a forward (corners excluded)
  for (std::size_t i = (a + 1) % n; i != b; i = (i + 1) % n) one.push_back(ring[i]);
  for (std::size_t i = (b + 1) % n; i != a; i = (i + 1) % n) other.push_back(ring[i]);
  if (one.empty() || other.empty()) return;
  auto mean_y = [&](const std::vector<Index>& ids) {
    Real y = 0;
    for (Index id : ids) y += v(1, id);
    return y / static_cast<Real>(ids.size());
  };
  if (mean_y(one) < mean_y(other)) std::swap(one, other);
  const Vec3 across = (v.col(ring[b]) - v.col(ring[a])).normalized();
  for (Index u : one) {
    Index best = other.front();
    for (Index l : other)
      if (std::abs((v.col(l) - v.col(u)).dot(across)) < std::abs((v.col(best) - v.col(u)).dot(across))) best = l;
    const Vec3 e = v.col(u) - v.col(best);
    if (!(e.norm() > 0)) continue;
    model.lid_pairs.push_back({u, best});
    model.lid_pair_dir.push_back(e.normalized());
  }
}

}  // namespace

Status attach_eye_contact(const EyeFit& fit, const std::vector<Index>& right_ring, const std::vector<Index>& left_ring,
                          Real stiffness, FaceModel& model) {
  if (!(stiffness >= 0) || !std::isfinite(stiffness)) return Status::error("eye contact stiffness must be finite and >= 0");
  model.has_eyes = true;
  model.eyes = fit;
  model.contact_stiffness = stiffness;
  model.contact_nodes.clear();
  model.contact_node_ball.clear();
  model.lid_pairs.clear();
  model.lid_pair_dir.clear();
  for (int b = 0; b < 2; ++b) model.contact_ball[b] = {fit.eye[b].centre, kEyeContactScale * fit.eye[b].radius};
  if (stiffness == 0) return Status::success();
  for (Index n = 0; n < model.n_surface; ++n) {
    const Vec3 p = model.node_rest.col(n);
    const Real d0 = (p - fit.eye[0].centre).norm(), d1 = (p - fit.eye[1].centre).norm();
    const int b = d0 <= d1 ? 0 : 1;
    const Real d = std::min(d0, d1);
    if (d >= 1.5 * fit.eye[b].radius) continue;
    if (d < model.contact_ball[b].radius)
      return Status::error("surface vertex " + std::to_string(n) + " lies inside the " + (b ? "left" : "right") +
                           " eyeball at rest");
    model.contact_nodes.push_back(n);
    model.contact_node_ball.push_back(static_cast<std::uint8_t>(b));
  }
  pair_margins(model.node_rest, right_ring, model);
  pair_margins(model.node_rest, left_ring, model);
  return Status::success();
}

}  // namespace physface
