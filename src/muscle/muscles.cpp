#include "physface/muscle/muscles.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

namespace physface {

const char* muscle_type_name(MuscleType type) {
  switch (type) {
    case MuscleType::linear: return "linear";
    case MuscleType::sheet: return "sheet";
    case MuscleType::sphincter: return "sphincter";
  }
  return "?";
}

Index MuscleRig::find(const std::string& name) const {
  for (Index i = 0; i < n_muscles(); ++i)
    if (names[i] == name) return i;
  return -1;
}

Vec3 jaw_rotate(const JawSpec& jaw, Real jaw_deg, const Vec3& p) {
  if (!jaw.enabled || jaw_deg == 0) return p;
  const Eigen::AngleAxis<Real> rot(jaw_deg * M_PI / 180.0, jaw.axis.normalized());
  return jaw.pivot + rot * (p - jaw.pivot);
}

namespace {

constexpr Real kHalfPi = M_PI / 2;

// the displacement of a node at surface point p per unit contraction; zero outside the zone
Vec3 unit_displacement(const MuscleSpec& m, const Vec3& p) {
  switch (m.type) {
    case MuscleType::linear: {
      // eq. 7: cosine blend of distance to the attachment, radius a_i
      const Real r = (m.attachment - p).norm();
      if (r > m.radius) return Vec3::Zero();
      Real b = std::cos(r / m.radius * kHalfPi);
      if (m.zone_deg > 0) {
        // Waters' zone: a cone around the axis emergence -> attachment
        const Vec3 axis = m.attachment - m.emergence, to_p = p - m.emergence;
        const Real c = axis.dot(to_p) / (axis.norm() * to_p.norm() + 1e-300);
        const Real angle = std::acos(std::clamp<Real>(c, -1, 1)) * 180.0 / M_PI;
        if (angle > m.zone_deg) return Vec3::Zero();
        b *= std::cos(angle / m.zone_deg * kHalfPi);
      }
      // eq. 6: x' = x + c b m, with m = m^e - m^a scaled by the muscle's strength
      return m.strength * b * (m.emergence - m.attachment);
    }
    case MuscleType::sheet: {
      const Vec3 line = m.attachment_end - m.attachment;
      const Real line_len = line.norm();
      const Vec3 t = line / line_len;
      Vec3 d = m.emergence - m.attachment;
      d -= d.dot(t) * t;
      d.normalize();
      const Vec3 q = p - m.attachment;
      const Real u = q.dot(t), w = q.dot(d);
      // across the sheet: full inside the line, cosine fall-off over `radius` beyond its ends
      const Real beyond = u < 0 ? -u : (u > line_len ? u - line_len : 0.0);
      if (beyond > m.radius) return Vec3::Zero();
      Real b = std::cos(beyond / m.radius * kHalfPi);
      // along the fibres: strongest at the attachment line, fading toward the emergence and below it
      if (w < -m.radius || w > m.length) return Vec3::Zero();
      b *= w < 0 ? std::cos(-w / m.radius * kHalfPi) : std::cos(w / m.length * kHalfPi);
      return m.strength * b * m.length * d;
    }
    case MuscleType::sphincter: {
      // fibres loop the orifice and draw toward the virtual centre, strongest half-way out
      const Vec3 q = p - m.centre;
      const Real rho = std::sqrt(q.x() * q.x() / (m.semi_x * m.semi_x) + q.y() * q.y() / (m.semi_y * m.semi_y));
      if (rho >= 1) return Vec3::Zero();
      const Real b = std::cos(rho * kHalfPi);
      return -m.strength * b * Vec3(q.x(), q.y(), 0.0);
    }
  }
  return Vec3::Zero();
}

}  // namespace

Status attach_muscles(const MuscleSetSpec& spec, FaceModel& model, MuscleRig& rig) {
  rig = MuscleRig{};
  model.drives.clear();
  model.jaw_node_weight.clear();
  std::vector<Real> jaw_surface_weight(model.n_surface, 0.0);
  std::set<std::string> seen;
  std::map<Index, Index> drive_of_node;   // fascia node -> drive index
  std::vector<Real> drive_weight;
  struct Entry { Index drive; Vec3 disp; };
  std::vector<std::vector<Entry>> per_muscle;

  // the eyeballs and the lids' contact with them
  model.has_eyes = false;
  model.contact_nodes.clear();
  model.contact_node_ball.clear();
  model.lid_pairs.clear();
  model.lid_pair_dir.clear();
  if (spec.eyes.enabled) {
    EyeFit fit;
    if (Status s = fit_eyeballs(model.surface.vertices, spec.eyes.right_ring, spec.eyes.left_ring, &fit); !s)
      return Status::error(spec.source + ": eyes: " + s.message);
    if (Status s = attach_eye_contact(fit, spec.eyes.right_ring, spec.eyes.left_ring, spec.eyes.contact_stiffness, model); !s)
      return Status::error(spec.source + ": eyes: " + s.message);
  }

  // jaw first: drives in the jaw region follow the mandible
  model.has_jaw = spec.jaw.enabled;
  model.surface_on_jaw.assign(model.n_surface, 0);
  model.jaw_nodes.clear();
  if (spec.jaw.enabled) {
    if (!(spec.jaw.axis.norm() > 0)) return Status::error(spec.source + ": jaw.axis must be a non-zero vector");
    if (!(spec.jaw.max_deg > spec.jaw.min_deg))
      return Status::error(spec.source + ": jaw.max_deg must exceed jaw.min_deg");
    for (Index v : spec.jaw.region) {
      if (v < 0 || v >= model.n_surface)
        return Status::error(spec.source + ": jaw.region vertex " + std::to_string(v) + " is outside the mesh (0.." +
                             std::to_string(model.n_surface - 1) + ")");
      model.surface_on_jaw[v] = 1;
    }
    // on a refined surface the region also holds the vertices made on its edges (both ends in
    // it): the same area as on the input mesh
    const auto& parents = model.surface.midpoint_of;
    const bool refined = static_cast<Index>(parents.size()) == model.n_surface;
    auto is_input = [&](Index v) { return !refined || parents[v][0] < 0; };
    const std::vector<Index> made = refined ? subdivision_order(model.surface) : std::vector<Index>{};
    for (Index v : made)
      if (model.surface_on_jaw[parents[v][0]] && model.surface_on_jaw[parents[v][1]]) model.surface_on_jaw[v] = 1;
    // the mandible is rigid, but the soft tissue that joins it to the skull (mouth corners, cheeks)
    // is not: on the input's vertices the rotation tapers smoothly to zero within `blend` of the
    // region's edge
    std::vector<Index> outside;
    for (Index v = 0; v < model.n_surface; ++v)
      if (is_input(v) && !model.surface_on_jaw[v]) outside.push_back(v);
    jaw_surface_weight.assign(model.n_surface, 0.0);
    for (Index v = 0; v < model.n_surface; ++v) {
      if (!is_input(v) || !model.surface_on_jaw[v]) continue;
      Real d = 1e300;
      for (Index u : outside) d = std::min(d, (model.surface.vertices.col(v) - model.surface.vertices.col(u)).norm());
      const Real s = spec.jaw.blend > 0 ? std::clamp<Real>(d / spec.jaw.blend, 0, 1) : 1.0;
      jaw_surface_weight[v] = s * s * (3 - 2 * s);  // smoothstep
    }
    // a refined vertex takes the mean of the two it was made between: the input's rotation field,
    // interpolated, so the refined jaw moves its tissue as the input's does
    for (Index v : made) jaw_surface_weight[v] = 0.5 * (jaw_surface_weight[parents[v][0]] + jaw_surface_weight[parents[v][1]]);
    for (Index v = 0; v < model.n_surface; ++v)
      if ((model.surface_on_jaw[v] || jaw_surface_weight[v] > 0) && model.vertex_bone[v] >= 0) {
        model.jaw_nodes.push_back(model.vertex_bone[v]);
        model.jaw_node_weight.push_back(jaw_surface_weight[v]);
      }
    model.jaw_pivot = spec.jaw.pivot;
    model.jaw_axis = spec.jaw.axis.normalized();
  }

  for (const MuscleSpec& m : spec.muscles) {
    const std::string where = m.source.empty() ? spec.source : m.source;
    if (!seen.insert(m.name).second) return Status::error(where + ": muscle '" + m.name + "' is defined twice");
    if (m.type == MuscleType::linear && (m.emergence - m.attachment).norm() < 1e-9)
      return Status::error(where + ": muscle '" + m.name + "' has zero length (emergence == attachment)");
    if (m.type == MuscleType::sheet && (m.attachment_end - m.attachment).norm() < 1e-9)
      return Status::error(where + ": sheet muscle '" + m.name + "' has a zero-length attachment line");
    if (!(m.radius > 0) || !(m.strength >= 0) || !(m.length > 0) || !(m.semi_x > 0) || !(m.semi_y > 0))
      return Status::error(where + ": muscle '" + m.name + "' needs radius, length, semi axes > 0 and strength >= 0");
    std::vector<Entry> entries;
    for (Index v = 0; v < model.n_surface; ++v) {
      const Index fascia = model.vertex_fascia[v];
      if (fascia < 0) continue;
      const Vec3 disp = unit_displacement(m, model.surface.vertices.col(v));
      const Real norm = disp.norm();
      if (norm <= 0) continue;
      auto [it, inserted] = drive_of_node.try_emplace(fascia, static_cast<Index>(drive_weight.size()));
      if (inserted) drive_weight.push_back(0);
      entries.push_back({it->second, disp});
    }
    if (entries.empty())
      return Status::error(where + ": the zone of muscle '" + m.name + "' touches no node of the mesh (check its " +
                           (m.type == MuscleType::sphincter ? "centre and semi axes" : "attachment and radius") + ")");
    // drive weight: the largest blend any muscle gives the node (order-independent)
    Real peak = 0;
    for (const auto& e : entries) peak = std::max(peak, e.disp.norm());
    for (const auto& e : entries) drive_weight[e.drive] = std::max(drive_weight[e.drive], e.disp.norm() / peak);
    rig.names.push_back(m.name);
    rig.types.push_back(m.type);
    per_muscle.push_back(std::move(entries));
  }

  // drives in ascending node order so the force loop is deterministic and cache friendly
  std::vector<std::pair<Index, Index>> order(drive_of_node.begin(), drive_of_node.end());
  std::vector<Index> fascia_vertex(model.n_nodes, -1);
  for (Index v = 0; v < model.n_surface; ++v)
    if (model.vertex_fascia[v] >= 0) fascia_vertex[model.vertex_fascia[v]] = v;
  std::vector<Index> remap(drive_weight.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    const auto [node, old] = order[k];
    remap[old] = static_cast<Index>(k);
    DriveNode d;
    d.node = node;
    d.stiffness = spec.drive_stiffness * drive_weight[old];
    const Index v = fascia_vertex[node];
    d.jaw_weight = spec.jaw.enabled && v >= 0 ? jaw_surface_weight[v] : 0.0;
    model.drives.push_back(d);
  }
  Index total = 0;
  for (const auto& e : per_muscle) total += static_cast<Index>(e.size());
  rig.unit_disp.resize(3, total);
  Index k = 0;
  for (const auto& entries : per_muscle) {
    rig.adr.push_back(k);
    rig.num.push_back(static_cast<Index>(entries.size()));
    for (const auto& e : entries) {
      rig.drive_id.push_back(remap[e.drive]);
      rig.unit_disp.col(k++) = e.disp;
    }
  }
  rig.drive_reach.assign(model.drives.size(), 0.0);
  for (Index c = 0; c < total; ++c) {
    Real& reach = rig.drive_reach[static_cast<std::size_t>(rig.drive_id[c])];
    reach = std::max(reach, rig.unit_disp.col(c).norm());
  }
  rig.jaw = spec.jaw;
  if (rig.jaw.enabled) rig.jaw.axis.normalize();
  return Status::success();
}

void apply_controls(const FaceModel& model, const MuscleRig& rig, const Controls& c, SimState& s) {
  const Real jaw = model.has_jaw ? c.jaw_deg : 0.0;
  auto rotation = [&](Real weight) {
    return Eigen::AngleAxis<Real>(weight * jaw * M_PI / 180.0, model.jaw_axis).toRotationMatrix();
  };
  // eq. 6: the summed displacements, accumulated in place (called every step by animations)
  s.drive_target.setZero();
  for (Index i = 0; i < rig.n_muscles(); ++i) {
    const Real ci = i < static_cast<Index>(c.contraction.size()) ? c.contraction[i] : 0.0;
    if (ci == 0) continue;
    for (Index k = rig.adr[i]; k < rig.adr[i] + rig.num[i]; ++k) s.drive_target.col(rig.drive_id[k]) += ci * rig.unit_disp.col(k);
  }
  // targets start at rest, rotated with the jaw where the node sits on the mandible
  for (std::size_t d = 0; d < model.drives.size(); ++d) {
    const DriveNode& dn = model.drives[d];
    const Vec3 rest = model.node_rest.col(dn.node);
    const Index col = static_cast<Index>(d);
    Vec3 disp = s.drive_target.col(col);
    // saturation: the summed pull reaches no farther than the strongest single muscle's
    if (d < rig.drive_reach.size()) {
      const Real reach = rig.drive_reach[d], norm = disp.norm();
      if (norm > reach) disp *= reach / norm;
    }
    if (dn.jaw_weight > 0 && jaw != 0) {
      const Eigen::Matrix3d R = rotation(dn.jaw_weight);
      s.drive_target.col(col) = model.jaw_pivot + R * (rest - model.jaw_pivot) + R * disp;
    } else {
      s.drive_target.col(col) = rest + disp;
    }
  }
  // prescribed mandible bone
  for (std::size_t k = 0; k < model.jaw_nodes.size(); ++k) {
    const Index n = model.jaw_nodes[k];
    s.x.col(n) = model.jaw_pivot + rotation(model.jaw_node_weight[k]) * (model.node_rest.col(n) - model.jaw_pivot);
    s.v.col(n).setZero();
  }
}

}  // namespace physface
