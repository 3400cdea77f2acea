// Eyes, teeth and mouth cavity: fitting them to the face's contours, and their meshes.
// As in Waters' face, they are rigid props behind the skin's openings; the lower row of teeth
// and the cavity floor follow the jaw hinge.
#include "physface/render/face_decor.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Geometry>

#include "physface/model/eyes.h"
#include "render_internal.h"

namespace physface {
namespace {

constexpr Real kPi = 3.14159265358979323846;

// ---- fitting constants (fractions of the eye width W_e or the mouth width W_m) ----
constexpr Real kToothHeightPerMouth = 0.22;
constexpr Real kToothDepthPerMouth = 0.07;
constexpr Real kTeethRecess = 0.07;         // biting edge behind the lips' midline, at the centre
constexpr Real kTeethRecessCorners = 0.06;  // extra recess at the corners (the arch curves back)
constexpr Real kOverbite = 0.03;            // lower edge above the upper edge, behind it (at most)
constexpr Real kUpperTeethShow = 0.3;       // of the lip gap: upper edge below the upper lip's inner edge
constexpr Real kLowerTeethShow = 0.08;      // of the lip gap: lower edge above the lower lip's inner edge
constexpr Real kLowerTeethReach = 0.5;      // the lower row's reach behind the corners, of the upper's
constexpr Real kArchCurve = 0.03;           // biting edges rise toward the corners
constexpr Real kTeethBeyondCorners = 0.14;  // the rows continue this far behind the corners
constexpr int kArcSamples = 21;

Vec3 centroid(const Matrix3X& v, const std::vector<Index>& ids) {
  Vec3 c = Vec3::Zero();
  for (Index id : ids) c += v.col(id);
  return c / static_cast<Real>(ids.size());
}

// the contour's points, ordered from -x to +x
std::vector<Vec3> contour_points(const Matrix3X& v, const std::vector<Index>& ids) {
  std::vector<Vec3> points;
  for (Index id : ids) points.push_back(v.col(id));
  if (points.front().x() > points.back().x()) std::reverse(points.begin(), points.end());
  return points;
}

// `n` points evenly spaced by arc length along a polyline
std::vector<Vec3> resample(const std::vector<Vec3>& polyline, int n) {
  std::vector<Real> cumulative(polyline.size(), 0.0);
  for (std::size_t i = 1; i < polyline.size(); ++i)
    cumulative[i] = cumulative[i - 1] + (polyline[i] - polyline[i - 1]).norm();
  const Real length = cumulative.back();
  std::vector<Vec3> out;
  std::size_t segment = 1;
  for (int k = 0; k < n; ++k) {
    const Real s = length * k / (n - 1);
    while (segment + 1 < polyline.size() && cumulative[segment] < s) ++segment;
    const Real span = cumulative[segment] - cumulative[segment - 1];
    const Real t = span > 0 ? std::clamp((s - cumulative[segment - 1]) / span, 0.0, 1.0) : 0.0;
    out.push_back((1 - t) * polyline[segment - 1] + t * polyline[segment]);
  }
  return out;
}

Status check_ids(const std::vector<Index>& ids, const char* name, Index n_vertices) {
  if (ids.empty()) return Status::success();
  if (ids.size() < 3)
    return Status::error(std::string("face decor: contour ") + name + " needs at least 3 vertex ids");
  for (Index id : ids)
    if (id < 0 || id >= n_vertices)
      return Status::error(std::string("face decor: contour ") + name + " has vertex id " +
                           std::to_string(id) + " outside 0.." + std::to_string(n_vertices - 1));
  return Status::success();
}

}  // namespace

bool FaceDecor::is_valid(std::string* why) const {
  auto fail = [&](const std::string& message) {
    if (why) *why = "face decor: " + message;
    return false;
  };
  auto finite_points = [](const std::vector<Vec3>& points) {
    return std::all_of(points.begin(), points.end(), [](const Vec3& p) { return p.allFinite(); });
  };
  if (eyes) {
    if (!eye_centre[0].allFinite() || !eye_centre[1].allFinite()) return fail("eye centres must be finite");
    if (!(eye_radius > 0) || !std::isfinite(eye_radius)) return fail("eye_radius must be positive");
    if (!(iris_radius >= 0) || !(iris_radius < eye_radius * kPi))
      return fail("iris_radius must be in [0, pi x eye_radius)");
    if (!gaze.allFinite() || gaze.norm() < 1e-9) return fail("gaze must be a finite non-zero vector");
  }
  if (teeth) {
    if (!(tooth_height > 0) || !(tooth_depth > 0) || !std::isfinite(tooth_height) || !std::isfinite(tooth_depth))
      return fail("tooth_height and tooth_depth must be positive");
    if (!finite_points(upper_teeth_arc) || !finite_points(lower_teeth_arc)) return fail("teeth arcs must be finite");
  }
  if (mouth_cavity) {
    if (!cavity_centre.allFinite() || !cavity_radii.allFinite() || !(cavity_radii.minCoeff() > 0))
      return fail("cavity_centre must be finite and cavity_radii positive");
  }
  if ((teeth || mouth_cavity) &&
      (!jaw_pivot.allFinite() || !jaw_axis.allFinite() || jaw_axis.norm() < 1e-9 || !std::isfinite(jaw_angle_deg)))
    return fail("jaw_pivot, jaw_axis (non-zero) and jaw_angle_deg must be finite");
  return true;
}

FaceFeatureIds mediapipe_face_feature_ids() {
  FaceFeatureIds ids;
  ids.right_eye_ring = {33, 246, 161, 160, 159, 158, 157, 173, 133, 155, 154, 153, 145, 144, 163, 7};
  ids.left_eye_ring = {263, 466, 388, 387, 386, 385, 384, 398, 362, 382, 381, 380, 374, 373, 390, 249};
  ids.upper_inner_lip = {78, 191, 80, 81, 82, 13, 312, 311, 310, 415, 308};
  ids.lower_inner_lip = {78, 95, 88, 178, 87, 14, 317, 402, 318, 324, 308};
  return ids;
}

SkinMarkingIds mediapipe_skin_marking_ids() {
  SkinMarkingIds ids;
  ids.brow_upper = {std::vector<Index>{70, 63, 105, 66, 107}, std::vector<Index>{300, 293, 334, 296, 336}};
  ids.brow_lower = {std::vector<Index>{46, 53, 52, 65, 55}, std::vector<Index>{276, 283, 282, 295, 285}};
  ids.lips_outer_upper = {61, 185, 40, 39, 37, 0, 267, 269, 270, 409, 291};
  ids.lips_outer_lower = {61, 146, 91, 181, 84, 17, 314, 405, 321, 375, 291};
  // the mouth opening and the upper lid margins are the decor's contours (each eye ring starts
  // with its upper lid, canthus to canthus: 9 vertices)
  const FaceFeatureIds decor = mediapipe_face_feature_ids();
  ids.lips_inner_upper = decor.upper_inner_lip;
  ids.lips_inner_lower = decor.lower_inner_lip;
  ids.upper_lid = {std::vector<Index>(decor.right_eye_ring.begin(), decor.right_eye_ring.begin() + 9),
                   std::vector<Index>(decor.left_eye_ring.begin(), decor.left_eye_ring.begin() + 9)};
  return ids;
}

namespace {

// the closed polygon (x, y) through `a` and then `b` reversed
std::vector<Eigen::Vector2d> outline(const Matrix3X& v, const std::vector<Index>& a, const std::vector<Index>& b) {
  std::vector<Eigen::Vector2d> poly;
  for (Index id : a) poly.emplace_back(v(0, id), v(1, id));
  for (auto it = b.rbegin(); it != b.rend(); ++it) poly.emplace_back(v(0, *it), v(1, *it));
  return poly;
}

// even-odd rule
bool inside(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& p) {
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Eigen::Vector2d &a = poly[i], &b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      in = !in;
  }
  return in;
}

}  // namespace

Matrix3X skin_marking_colours(const Matrix3X& rest, const SkinMarkingIds& ids, const Vec3& skin) {
  // reflectances: brow hair, lip vermilion, lash line (multiplied by the lighting like the skin)
  const Vec3 brow(0.36, 0.25, 0.18), lip(0.74, 0.38, 0.37), lash(0.20, 0.13, 0.10);
  const Index n = static_cast<Index>(rest.cols());
  Matrix3X colours(3, n);
  colours.colwise() = skin;
  auto valid = [&](const std::vector<Index>& list) {
    return !list.empty() && std::all_of(list.begin(), list.end(), [&](Index id) { return id >= 0 && id < n; });
  };
  std::vector<char> on_contour(static_cast<std::size_t>(n), 0);
  auto paint_ids = [&](const std::vector<Index>& list, const Vec3& c, Real amount) {
    for (Index id : list) colours.col(id) = (1 - amount) * colours.col(id) + amount * c;
  };
  // lips: inside the outer outline (its vertices included) and not strictly inside the opening
  if (valid(ids.lips_outer_upper) && valid(ids.lips_outer_lower) && valid(ids.lips_inner_upper) &&
      valid(ids.lips_inner_lower)) {
    const auto outer = outline(rest, ids.lips_outer_upper, ids.lips_outer_lower);
    const auto opening = outline(rest, ids.lips_inner_upper, ids.lips_inner_lower);
    for (const auto* list : {&ids.lips_outer_upper, &ids.lips_outer_lower, &ids.lips_inner_upper, &ids.lips_inner_lower})
      for (Index id : *list) on_contour[static_cast<std::size_t>(id)] = 1;
    for (Index v = 0; v < n; ++v) {
      const Eigen::Vector2d p(rest(0, v), rest(1, v));
      if (on_contour[static_cast<std::size_t>(v)] || (inside(outer, p) && !inside(opening, p))) colours.col(v) = lip;
    }
  }
  // brows: the band between the upper and lower brow contours
  for (int side = 0; side < 2; ++side) {
    if (!valid(ids.brow_upper[side]) || !valid(ids.brow_lower[side])) continue;
    const auto band = outline(rest, ids.brow_upper[side], ids.brow_lower[side]);
    // the contours' own vertices lie on the polygon, where the even-odd test goes either way by
    // rounding (it did on one side only: a lopsided brow); they are painted below, by amount
    std::vector<char> on_band(static_cast<std::size_t>(n), 0);
    for (const auto* list : {&ids.brow_upper[side], &ids.brow_lower[side]})
      for (Index id : *list) on_band[static_cast<std::size_t>(id)] = 1;
    for (Index v = 0; v < n; ++v)
      if (!on_band[static_cast<std::size_t>(v)] && inside(band, Eigen::Vector2d(rest(0, v), rest(1, v))))
        colours.col(v) = brow;
    // the hair thins toward the band's upper edge; the Gouraud blend carries it one triangle out
    paint_ids(ids.brow_upper[side], brow, 0.55);
    paint_ids(ids.brow_lower[side], brow, 0.85);
  }
  // lash line: the upper lid margins, corners lighter
  for (int side = 0; side < 2; ++side) {
    const auto& lid = ids.upper_lid[side];
    if (!valid(lid)) continue;
    for (std::size_t k = 0; k < lid.size(); ++k) {
      const bool corner = k == 0 || k + 1 == lid.size();
      colours.col(lid[k]) = (corner ? 0.4 : 0.85) * lash + (corner ? 0.6 : 0.15) * Vec3(colours.col(lid[k]));
    }
  }
  return colours;
}

Matrix3X skin_marking_colours(const TriMesh& rest, const SkinMarkingIds& ids, const Vec3& skin) {
  Matrix3X colours = skin_marking_colours(rest.vertices, ids, skin);
  for (Index v : subdivision_order(rest)) {
    const auto& parents = rest.midpoint_of[static_cast<std::size_t>(v)];
    colours.col(v) = 0.5 * (colours.col(parents[0]) + colours.col(parents[1]));
  }
  return colours;
}

FaceDecor make_face_decor(const Matrix3X& rest, const FaceFeatureIds& ids, Status* status) {
  const Index n = static_cast<Index>(rest.cols());
  for (const auto& [list, name] : {std::pair{&ids.right_eye_ring, "right_eye_ring"},
                                   std::pair{&ids.left_eye_ring, "left_eye_ring"},
                                   std::pair{&ids.upper_inner_lip, "upper_inner_lip"},
                                   std::pair{&ids.lower_inner_lip, "lower_inner_lip"}}) {
    Status check = check_ids(*list, name, n);
    if (!check) {
      if (status) *status = check;
      return {};
    }
  }
  if (status) *status = Status::success();

  FaceDecor decor;
  decor.gaze = Vec3::UnitZ();
  const bool has_eyes = !ids.right_eye_ring.empty() && !ids.left_eye_ring.empty();
  const bool has_mouth = !ids.upper_inner_lip.empty() && !ids.lower_inner_lip.empty();

  // eyes: one radius for both, from the mean eye width, so a symmetric face stays symmetric
  Real eye_level = 0;
  if (has_eyes) {
    EyeFit fit;
    if (Status s = fit_eyeballs(rest, ids.right_eye_ring, ids.left_eye_ring, &fit); !s) {
      if (status) *status = Status::error("face decor: " + s.message);
      return {};
    }
    decor.eyes = true;
    decor.eye_radius = fit.eye[0].radius;
    decor.iris_radius = fit.iris_radius;
    decor.gaze = fit.gaze;
    decor.eye_centre = {fit.eye[0].centre, fit.eye[1].centre};
    eye_level = 0.5 * (centroid(rest, ids.right_eye_ring).y() + centroid(rest, ids.left_eye_ring).y());
  }

  if (has_mouth) {
    const auto upper = resample(contour_points(rest, ids.upper_inner_lip), kArcSamples);
    const auto lower = resample(contour_points(rest, ids.lower_inner_lip), kArcSamples);
    const Real mouth_width = (upper.back() - upper.front()).norm();
    const Real half_width = 0.5 * mouth_width;
    const Vec3 middle = 0.5 * (upper[kArcSamples / 2] + lower[kArcSamples / 2]);
    const Real gap = std::max(0.0, upper[kArcSamples / 2].y() - lower[kArcSamples / 2].y());

    // teeth: the upper biting edge a third of the lip gap below the upper lip's inner edge, so the
    // relaxed, parted lips show a sliver of the upper incisors (1-2 mm, as real faces do) and more
    // as the lips part
    decor.teeth = true;
    decor.tooth_height = kToothHeightPerMouth * mouth_width;
    decor.tooth_depth = kToothDepthPerMouth * mouth_width;
    const Real upper_edge = upper[kArcSamples / 2].y() - kUpperTeethShow * gap;
    const Real lower_edge =
        std::min(lower[kArcSamples / 2].y() + kLowerTeethShow * gap, upper_edge + kOverbite * mouth_width);
    for (int i = 0; i < kArcSamples; ++i) {
      const Vec3 mid = 0.5 * (upper[i] + lower[i]);
      const Real s = half_width > 0 ? (mid.x() - middle.x()) / half_width : 0.0;
      const Real rise = kArchCurve * mouth_width * s * s;
      const Vec3 u(middle.x() + 0.94 * (mid.x() - middle.x()), upper_edge + rise,
                   mid.z() - (kTeethRecess + kTeethRecessCorners * s * s) * mouth_width);
      // the lower row's edge just above the lower lip's inner edge: the relaxed, parted lips show
      // a dark slit, not teeth (the canonical mesh's mouth rests slightly open)
      const Vec3 l(middle.x() + 0.90 * (mid.x() - middle.x()), lower_edge + rise, u.z() - 1.1 * decor.tooth_depth);
      decor.upper_teeth_arc.push_back(u);
      decor.lower_teeth_arc.push_back(l);
    }
    // the arch goes on past the mouth corners toward the molars, mostly straight back
    // (the lower row less far: seen through an open mouth's far corner it would stand out as a tusk)
    for (auto* arc : {&decor.upper_teeth_arc, &decor.lower_teeth_arc}) {
      const Real reach = (arc == &decor.lower_teeth_arc ? kLowerTeethReach : 1.0) * kTeethBeyondCorners * mouth_width;
      const Vec3 left_end = arc->front(), right_end = arc->back();
      const Vec3 left_dir = Vec3(-0.25, 0, -1).normalized(), right_dir = Vec3(0.25, 0, -1).normalized();
      for (int k = 1; k <= 2; ++k) {
        arc->insert(arc->begin(), left_end + left_dir * (reach * k / 2));
        arc->push_back(right_end + right_dir * (reach * k / 2));
      }
    }

    // cavity: a dark bowl whose rim lies behind the deepest lip point, wider than the mouth
    Real deepest = upper.front().z();
    for (const auto& p : upper) deepest = std::min(deepest, p.z());
    for (const auto& p : lower) deepest = std::min(deepest, p.z());
    decor.mouth_cavity = true;
    decor.cavity_centre = Vec3(middle.x(), middle.y(), deepest - 0.10 * mouth_width);
    decor.cavity_radii = Vec3(0.62 * mouth_width, 0.45 * mouth_width, 0.55 * mouth_width);

    // jaw hinge estimate: behind the face, a third of the way from the eyes down to the mouth
    const Real level = has_eyes ? eye_level - 0.35 * (eye_level - middle.y()) : middle.y() + mouth_width;
    decor.jaw_pivot = Vec3(middle.x(), level, rest.row(2).minCoeff());
    decor.jaw_axis = Vec3::UnitX();
  }
  return decor;
}

namespace render_internal {
namespace {

// appends a triangle wound counter-clockwise around the side its vertex normals point to
void add_triangle(SolidMesh* mesh, std::uint32_t a, std::uint32_t b, std::uint32_t c) {
  const auto& p = mesh->positions;
  const Vec3f face = (p[b] - p[a]).cross(p[c] - p[a]);
  const Vec3f hint = mesh->normals[a] + mesh->normals[b] + mesh->normals[c];
  if (face.dot(hint) < 0) std::swap(b, c);
  mesh->indices.insert(mesh->indices.end(), {a, b, c});
}

std::uint32_t add_vertex(SolidMesh* mesh, const Vec3& p, const Vec3& n, const Vec3& colour) {
  mesh->positions.push_back(p.cast<float>());
  mesh->normals.push_back(n.normalized().cast<float>());
  mesh->colours.push_back(colour.cast<float>());
  return mesh->n_vertices() - 1;
}

// a grid of rings x segments (segments wrap around) joined into triangles
void stitch_rings(SolidMesh* mesh, std::uint32_t first, int rings, int segments) {
  for (int r = 0; r + 1 < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const std::uint32_t a = first + r * segments + s;
      const std::uint32_t b = first + r * segments + (s + 1) % segments;
      const std::uint32_t c = a + segments, d = b + segments;
      add_triangle(mesh, a, b, d);
      add_triangle(mesh, a, d, c);
    }
}

void orthonormal_basis(const Vec3& axis, Vec3* u, Vec3* v) {
  *u = axis.cross(Vec3::UnitY());
  if (u->squaredNorm() < 1e-12) *u = axis.cross(Vec3::UnitX());
  u->normalize();
  *v = axis.cross(*u).normalized();
}

// eyeball: rings of latitude about the gaze axis, with doubled rings at the pupil and iris
// edges so the colour changes sharply there instead of blurring across a triangle
void append_eyeball(const Vec3& centre, Real radius, Real iris_radius, const Vec3& gaze, SolidMesh* mesh) {
  constexpr int kSegments = 48;
  const Vec3 pupil(0.02, 0.02, 0.025), iris_inner(0.47, 0.31, 0.17), iris_outer(0.30, 0.19, 0.10),
      limbus(0.14, 0.09, 0.06), sclera(0.90, 0.88, 0.84);
  const Real iris_angle = std::min(iris_radius / radius, 0.9);
  const Real pupil_angle = 0.42 * iris_angle;
  struct Ring {
    Real angle;
    Vec3 colour;
  };
  constexpr int kIrisRings = 7, kScleraRings = 16;
  std::array<Ring, kIrisRings + kScleraRings> rings{{{0.0, pupil},
                                                     {pupil_angle, pupil},
                                                     {pupil_angle, iris_inner},
                                                     {0.5 * (pupil_angle + iris_angle), 0.5 * (iris_inner + iris_outer)},
                                                     {0.9 * iris_angle, iris_outer},
                                                     {iris_angle, limbus},
                                                     {iris_angle, sclera}}};
  for (int k = 1; k <= kScleraRings; ++k)
    rings[kIrisRings + k - 1] = {iris_angle + (kPi - iris_angle) * k / kScleraRings, sclera};

  Vec3 u, v;
  const Vec3 g = gaze.normalized();
  orthonormal_basis(g, &u, &v);
  const std::uint32_t first = mesh->n_vertices();
  for (const auto& ring : rings)
    for (int s = 0; s < kSegments; ++s) {
      const Real phi = 2 * kPi * s / kSegments;
      const Vec3 dir = std::cos(ring.angle) * g + std::sin(ring.angle) * (std::cos(phi) * u + std::sin(phi) * v);
      add_vertex(mesh, centre + radius * dir, dir, ring.colour);
    }
  stitch_rings(mesh, first, static_cast<int>(rings.size()), kSegments);
}

// one row of teeth: boxes along the arc, their biting edge on the arc, crowns toward `root`
// (+y for the upper row, -y for the lower); the side teeth are shaded as the mouth darkens
void append_teeth_row(const std::vector<Vec3>& arc, Real height, Real depth, Real root,
                      const Eigen::Matrix3d& rotation, const Vec3& pivot, SolidMesh* mesh) {
  if (arc.size() < 2 || height <= 0) return;
  std::vector<Real> cumulative(arc.size(), 0.0);
  for (std::size_t i = 1; i < arc.size(); ++i) cumulative[i] = cumulative[i - 1] + (arc[i] - arc[i - 1]).norm();
  const Real length = cumulative.back();
  if (length <= 0) return;
  auto at = [&](Real s) {
    std::size_t i = 1;
    while (i + 1 < arc.size() && cumulative[i] < s) ++i;
    const Real span = cumulative[i] - cumulative[i - 1];
    const Real t = span > 0 ? std::clamp((s - cumulative[i - 1]) / span, 0.0, 1.0) : 0.0;
    return Vec3((1 - t) * arc[i - 1] + t * arc[i]);
  };
  // an even count keeps a gap on the midline, between the central incisors
  const int n_teeth = std::max(2, 2 * static_cast<int>(std::lround(length / (2 * 0.75 * height))));
  const Real pitch = length / n_teeth, gap = 0.08 * pitch;
  const Vec3 enamel(0.93, 0.90, 0.80);
  auto place = [&](const Vec3& p) { return Vec3(pivot + rotation * (p - pivot)); };

  for (int k = 0; k < n_teeth; ++k) {
    const Vec3 a = at(k * pitch + 0.5 * gap), b = at((k + 1) * pitch - 0.5 * gap);
    const Vec3 along = (b - a).normalized();
    const Vec3 front = along.cross(Vec3::UnitY()).normalized();
    const Vec3 up(0, root * height, 0), back = -front * depth;
    const Real s = (k + 0.5) / n_teeth * 2 - 1;  // -1..1 across the row
    const Vec3 colour = enamel * (1.0 - 0.45 * s * s);
    const Vec3 lip_side = Vec3(0, -root, 0);     // normal of the biting face
    // corners: 0..3 the front face (edge a, edge b, crown b, crown a), 4..7 the same at the back
    const Vec3 corner[8] = {a, b, b + up, a + up, a + back, b + back, b + up + back, a + up + back};
    struct Face {
      int v[4];
      Vec3 normal;
    };
    const Face faces[5] = {{{0, 1, 2, 3}, front},
                           {{4, 5, 6, 7}, -front},
                           {{0, 3, 7, 4}, -along},
                           {{1, 5, 6, 2}, along},
                           {{0, 4, 5, 1}, lip_side}};
    for (int f = 0; f < 5; ++f) {
      const Face& face = faces[f];
      const Vec3 normal = rotation * face.normal;
      std::uint32_t id[4];
      for (int c = 0; c < 4; ++c) {
        // tilt the front face's normals sideways at its edges: the tooth reads as rounded
        Vec3 n = normal;
        if (f == 0) {
          const Real side = (face.v[c] == 0 || face.v[c] == 3) ? -0.6 : 0.6;
          n = rotation * (front + side * along);
        }
        id[c] = add_vertex(mesh, place(corner[face.v[c]]), n, colour);
      }
      add_triangle(mesh, id[0], id[1], id[2]);
      add_triangle(mesh, id[0], id[2], id[3]);
    }
  }
}

// rotation of a point about the jaw hinge
Eigen::Matrix3d jaw_rotation(const FaceDecor& decor, Real fraction) {
  const Vec3 axis = decor.jaw_axis.squaredNorm() > 0 ? decor.jaw_axis.normalized() : Vec3::UnitX();
  return Eigen::AngleAxisd(fraction * decor.jaw_angle_deg * kPi / 180.0, axis).toRotationMatrix();
}

// cavity: the back half of an ellipsoid, lit from inside, darkening toward the throat; the part
// below the mouth line turns with the jaw, blended so the bowl does not tear open
void append_cavity(const FaceDecor& decor, SolidMesh* mesh) {
  constexpr int kSegments = 40, kRings = 10;
  const Vec3 c = decor.cavity_centre, r = decor.cavity_radii;
  if (r.minCoeff() <= 0) return;
  const Vec3 rim_colour(0.30, 0.09, 0.09);
  const std::uint32_t first = mesh->n_vertices();
  for (int k = 0; k < kRings; ++k) {
    const Real psi = 0.5 * kPi * k / (kRings - 1);
    for (int s = 0; s < kSegments; ++s) {
      const Real phi = 2 * kPi * s / kSegments;
      const Vec3 offset(r.x() * std::cos(phi) * std::cos(psi), r.y() * std::sin(phi) * std::cos(psi),
                        -r.z() * std::sin(psi));
      Vec3 inward = -offset.cwiseQuotient(r.cwiseProduct(r));
      if (k == kRings - 1) inward = Vec3::UnitZ();
      const Real below = std::clamp(-std::sin(phi) * std::cos(psi) / 0.35, 0.0, 1.0);
      const Real blend = below * below * (3 - 2 * below);
      const Eigen::Matrix3d rotation = jaw_rotation(decor, blend);
      add_vertex(mesh, decor.jaw_pivot + rotation * (c + offset - decor.jaw_pivot), rotation * inward,
                 rim_colour * (1.0 - 0.75 * std::sin(psi)));
    }
  }
  stitch_rings(mesh, first, kRings, kSegments);
}

}  // namespace

void build_decor_meshes(const FaceDecor& decor, SolidMesh* eyes, SolidMesh* teeth, SolidMesh* cavity) {
  eyes->clear();
  teeth->clear();
  cavity->clear();
  if (decor.eyes && decor.eye_radius > 0) {
    for (const auto& centre : decor.eye_centre)
      append_eyeball(centre, decor.eye_radius, decor.iris_radius, decor.gaze, eyes);
  }
  if (decor.teeth) {
    append_teeth_row(decor.upper_teeth_arc, decor.tooth_height, decor.tooth_depth, +1.0,
                     Eigen::Matrix3d::Identity(), decor.jaw_pivot, teeth);
    append_teeth_row(decor.lower_teeth_arc, decor.tooth_height, decor.tooth_depth, -1.0,
                     jaw_rotation(decor, 1.0), decor.jaw_pivot, teeth);
  }
  if (decor.mouth_cavity) append_cavity(decor, cavity);

  eyes->material = Material{Vec3(0.30, 0.30, 0.30), Vec3(0.9, 0.9, 0.9), Vec3(0.45, 0.45, 0.45), 60.0,
                            Vec3(0.2, 0.2, 0.2)};
  teeth->material = Material{Vec3(0.35, 0.35, 0.35), Vec3(0.9, 0.9, 0.8), Vec3(0.20, 0.20, 0.20), 30.0,
                             Vec3(0.3, 0.3, 0.25)};
  cavity->material = Material{Vec3(0.55, 0.55, 0.55), Vec3(0.3, 0.09, 0.09), Vec3::Zero(), 1.0,
                              Vec3(0.12, 0.04, 0.04)};
}

}  // namespace render_internal

namespace {

DecorPart to_part(const char* name, const render_internal::SolidMesh& mesh, bool on_jaw) {
  DecorPart part;
  part.name = name;
  part.on_jaw = on_jaw;
  const auto n = static_cast<Index>(mesh.positions.size());
  part.positions.resize(3, n);
  part.normals.resize(3, n);
  part.colours.resize(3, n);
  for (Index v = 0; v < n; ++v) {
    const auto k = static_cast<std::size_t>(v);
    part.positions.col(v) = mesh.positions[k].cast<Real>();
    part.normals.col(v) = mesh.normals[k].cast<Real>().normalized();
    part.colours.col(v) = mesh.colours[k].cast<Real>();
  }
  part.triangles.resize(3, static_cast<Index>(mesh.indices.size() / 3));
  for (std::size_t i = 0; i < mesh.indices.size(); ++i)
    part.triangles(static_cast<Index>(i % 3), static_cast<Index>(i / 3)) = static_cast<int>(mesh.indices[i]);
  return part;
}

}  // namespace

std::vector<DecorPart> decor_parts(const FaceDecor& decor) {
  FaceDecor rest = decor;
  rest.jaw_angle_deg = 0;
  render_internal::SolidMesh eyes, upper, lower, cavity;
  render_internal::build_decor_meshes(rest, &eyes, &upper, &cavity);  // upper: both rows at angle 0
  std::vector<DecorPart> parts;
  if (eyes.n_vertices()) parts.push_back(to_part("eyes", eyes, false));
  if (decor.teeth) {
    // the rows apart, so the lower one can hang on the jaw joint
    upper.clear();
    render_internal::append_teeth_row(rest.upper_teeth_arc, rest.tooth_height, rest.tooth_depth, +1.0,
                                      Eigen::Matrix3d::Identity(), rest.jaw_pivot, &upper);
    render_internal::append_teeth_row(rest.lower_teeth_arc, rest.tooth_height, rest.tooth_depth, -1.0,
                                      Eigen::Matrix3d::Identity(), rest.jaw_pivot, &lower);
    if (upper.n_vertices()) parts.push_back(to_part("upper_teeth", upper, false));
    if (lower.n_vertices()) parts.push_back(to_part("lower_teeth", lower, true));
  }
  if (cavity.n_vertices()) parts.push_back(to_part("mouth_cavity", cavity, false));
  return parts;
}

}  // namespace physface

