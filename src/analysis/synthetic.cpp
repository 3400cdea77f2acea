// Make-up regions, their outlines and the painted (cut) surface; image degradation; metrics.
//
// The paint is a per-vertex label (region or none). Its edge runs through one point on every mesh
// edge joining a painted and an unpainted vertex (at edge_fraction from the painted end), so within
// each crossed triangle the outline is one straight segment. For rendering, those triangles are cut
// along the segment with a thin strip on either side, so that Gouraud interpolation of the vertex
// colours gives a step edge (about 0.04 of an edge wide) instead of a ramp across the triangle.
#include "physface/analysis/synthetic.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <utility>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace physface {

namespace {

constexpr Real kPi = 3.14159265358979323846;

// lips: MediaPipe-derived upper and lower lip bodies plus the corners (outer 61/291, inner 78/308 and
// the vertices between them), so one region surrounds the mouth opening
std::vector<Index> lips_vertices() {
  std::vector<Index> v = {0,   11,  12,  13,  37,  38,  39,  40,  41,  42,  72,  73,  74,  80,  81,  82,  183, 184,
                          185, 191, 267, 268, 269, 270, 271, 272, 302, 303, 304, 310, 311, 312, 407, 408, 409, 415,
                          14,  15,  16,  17,  77,  84,  85,  86,  87,  88,  89,  90,  91,  95,  96,  146, 178, 179,
                          180, 181, 307, 314, 315, 316, 317, 318, 319, 320, 321, 324, 325, 375, 402, 403, 404, 405,
                          61,  76,  62,  78,  291, 306, 292, 308};
  return v;
}

struct Labels {
  std::vector<Index> of_vertex;  // region per vertex, -1 unpainted
};

Status make_labels(const Matrix3Xi& tris, Index n_vertices, const std::vector<MakeupRegion>& regions, Labels* out) {
  out->of_vertex.assign(static_cast<std::size_t>(n_vertices), -1);
  if (regions.empty()) return Status::error("make-up: no regions");
  for (std::size_t r = 0; r < regions.size(); ++r) {
    const MakeupRegion& reg = regions[r];
    if (reg.name.empty()) return Status::error("make-up region " + std::to_string(r) + ": no name");
    if (!(reg.edge_fraction > 0 && reg.edge_fraction < 1))
      return Status::error("make-up region " + reg.name + ": edge_fraction must lie in (0, 1)");
    if (reg.vertices.empty()) return Status::error("make-up region " + reg.name + ": no vertices");
    for (Index v : reg.vertices) {
      if (v < 0 || v >= n_vertices)
        return Status::error("make-up region " + reg.name + ": vertex " + std::to_string(v) + " is not in the mesh (" +
                             std::to_string(n_vertices) + " vertices)");
      Index& l = out->of_vertex[static_cast<std::size_t>(v)];
      if (l >= 0 && l != static_cast<Index>(r))
        return Status::error("make-up region " + reg.name + ": vertex " + std::to_string(v) + " is already painted by " +
                             regions[static_cast<std::size_t>(l)].name);
      l = static_cast<Index>(r);
    }
  }
  for (Index t = 0; t < tris.cols(); ++t) {
    Index seen = -1;
    for (int c = 0; c < 3; ++c) {
      const Index v = tris(c, t);
      if (v < 0 || v >= n_vertices) return Status::error("make-up: triangle " + std::to_string(t) + " has an invalid vertex id");
      const Index l = out->of_vertex[static_cast<std::size_t>(v)];
      if (l < 0) continue;
      if (seen >= 0 && seen != l)
        return Status::error("make-up regions " + regions[static_cast<std::size_t>(seen)].name + " and " +
                             regions[static_cast<std::size_t>(l)].name + " touch (triangle " + std::to_string(t) +
                             "): keep an unpainted vertex between them");
      seen = l;
    }
  }
  return Status::success();
}

// the odd vertex of a mixed triangle (the one whose painted/unpainted state differs from the other
// two), rotated first while keeping the cyclic order; -1 if the triangle is not crossed
int odd_corner(const Labels& lab, const Matrix3Xi& tris, Index t) {
  bool painted[3];
  for (int c = 0; c < 3; ++c) painted[c] = lab.of_vertex[static_cast<std::size_t>(tris(c, t))] >= 0;
  if (painted[0] == painted[1] && painted[1] == painted[2]) return -1;
  for (int c = 0; c < 3; ++c)
    if (painted[c] != painted[(c + 1) % 3] && painted[c] != painted[(c + 2) % 3]) return c;
  return -1;
}

Index region_of_triangle(const Labels& lab, const Matrix3Xi& tris, Index t) {
  for (int c = 0; c < 3; ++c) {
    const Index l = lab.of_vertex[static_cast<std::size_t>(tris(c, t))];
    if (l >= 0) return l;
  }
  return -1;
}

using Edge = std::pair<Index, Index>;  // (inside, outside)

}  // namespace

std::vector<MakeupRegion> mediapipe_makeup_regions() {
  std::vector<MakeupRegion> r;
  // the forehead top row and the temples down to eye level: the hairline runs along their inner edge
  r.push_back({"hairline", {10, 109, 67, 103, 54, 21, 162, 338, 297, 332, 284, 251, 389}, Vec3(0.06, 0.05, 0.04), 0.4});
  r.push_back({"brow_right", {46, 53, 52, 65, 55, 70, 63, 105, 66, 107}, Vec3(0.12, 0.08, 0.06), 0.5});
  r.push_back({"brow_left", {276, 283, 282, 295, 285, 300, 293, 334, 296, 336}, Vec3(0.12, 0.08, 0.06), 0.5});
  // from the ala down and out past the mouth corner, as the paper's subject had them drawn
  r.push_back({"nasolabial_right", {129, 203, 206, 216, 212}, Vec3(0.20, 0.11, 0.09), 0.4});
  r.push_back({"nasolabial_left", {358, 423, 426, 436, 432}, Vec3(0.20, 0.11, 0.09), 0.4});
  r.push_back({"nose_tip", {4, 1, 45, 275}, Vec3(0.18, 0.10, 0.09), 0.5});
  r.push_back({"lips", lips_vertices(), Vec3(0.45, 0.10, 0.12), 0.5});
  r.push_back({"chin", {199, 200, 208, 428}, Vec3(0.18, 0.10, 0.09), 0.5});
  return r;
}

Status makeup_outlines(const Matrix3Xi& tris, Index n_vertices, const std::vector<MakeupRegion>& regions,
                       std::vector<RegionOutline>* outlines) {
  Labels lab;
  if (Status s = make_labels(tris, n_vertices, regions, &lab); !s) return s;
  outlines->clear();
  // one directed segment per crossed triangle, region on its left (triangles are counter-clockwise)
  std::vector<std::map<Edge, Edge>> next(regions.size());
  std::vector<std::map<Edge, int>> in_degree(regions.size());
  for (Index t = 0; t < tris.cols(); ++t) {
    const int o = odd_corner(lab, tris, t);
    if (o < 0) continue;
    const Index O = tris(o, t), X = tris((o + 1) % 3, t), Y = tris((o + 2) % 3, t);
    const bool o_inside = lab.of_vertex[static_cast<std::size_t>(O)] >= 0;
    const Edge ex = o_inside ? Edge{O, X} : Edge{X, O};
    const Edge ey = o_inside ? Edge{O, Y} : Edge{Y, O};
    // odd vertex painted: from edge OX to edge OY keeps it on the left; unpainted: the reverse
    const Edge from = o_inside ? ex : ey, to = o_inside ? ey : ex;
    const std::size_t r = static_cast<std::size_t>(region_of_triangle(lab, tris, t));
    if (!next[r].emplace(from, to).second)
      return Status::error("make-up region " + regions[r].name + ": its boundary branches at edge " +
                           std::to_string(from.first) + "-" + std::to_string(from.second));
    in_degree[r][to] += 1;
    in_degree[r].emplace(from, 0);
  }
  for (std::size_t r = 0; r < regions.size(); ++r) {
    RegionOutline out;
    out.name = regions[r].name;
    out.region = static_cast<Index>(r);
    if (next[r].empty()) return Status::error("make-up region " + regions[r].name + ": has no boundary (paints everything?)");
    // an open chain starts at the edge nothing leads into
    Edge start = next[r].begin()->first;
    int starts = 0;
    for (const auto& [e, d] : in_degree[r]) {
      if (d > 1) return Status::error("make-up region " + regions[r].name + ": its boundary branches");
      if (d == 0) {
        start = e;
        ++starts;
      }
    }
    if (starts > 1) return Status::error("make-up region " + regions[r].name + ": its boundary is not one curve");
    out.closed = starts == 0;
    Edge e = start;
    std::size_t visited = 0;
    for (;;) {
      out.points.push_back({e.first, e.second, regions[r].edge_fraction});
      ++visited;
      auto it = next[r].find(e);
      if (it == next[r].end()) break;  // open end
      e = it->second;
      if (out.closed && e == start) break;
      if (visited > next[r].size() + 1) break;
    }
    // every segment must have been walked: otherwise the region has several boundary curves
    const std::size_t segments = next[r].size();
    const std::size_t walked = out.closed ? out.points.size() : out.points.size() - 1;
    if (walked != segments)
      return Status::error("make-up region " + regions[r].name + ": its boundary has several loops (" +
                           std::to_string(segments) + " segments, one curve of " + std::to_string(walked) + ")");
    outlines->push_back(std::move(out));
  }
  return Status::success();
}

Matrix3X outline_positions(const RegionOutline& outline, const Matrix3X& x) {
  Matrix3X p(3, static_cast<Index>(outline.points.size()));
  for (std::size_t k = 0; k < outline.points.size(); ++k) {
    const OutlinePoint& q = outline.points[k];
    p.col(static_cast<Index>(k)) = (1 - q.t) * x.col(q.inside) + q.t * x.col(q.outside);
    if (q.third >= 0) p.col(static_cast<Index>(k)) += q.s * (x.col(q.third) - x.col(q.inside));
  }
  return p;
}

Status paint_surface(const Matrix3Xi& tris, Index n_vertices, const std::vector<MakeupRegion>& regions, const Vec3& skin,
                     PaintedSurface* out, Real strip) {
  Labels lab;
  if (Status s = make_labels(tris, n_vertices, regions, &lab); !s) return s;
  for (const MakeupRegion& r : regions)
    if (!(strip > 0 && strip < std::min(r.edge_fraction, 1 - r.edge_fraction)))
      return Status::error("make-up region " + r.name + ": the transition strip does not fit its edge fraction");
  PaintedSurface& ps = *out;
  ps.from_a.clear();
  ps.from_b.clear();
  ps.weight.clear();
  std::vector<Vec3> colours;
  auto colour_of = [&](Index v) {
    const Index l = lab.of_vertex[static_cast<std::size_t>(v)];
    return l < 0 ? skin : regions[static_cast<std::size_t>(l)].colour;
  };
  for (Index v = 0; v < n_vertices; ++v) {
    ps.from_a.push_back(v);
    ps.from_b.push_back(v);
    ps.weight.push_back(0);
    colours.push_back(colour_of(v));
  }
  // the two strip vertices of a crossed edge, keyed by (from, to, near): near = on the `from` side
  std::map<std::pair<Edge, bool>, Index> cut;
  auto cut_vertex = [&](Index from, Index to, bool near_from) {
    // the paint boundary on edge (from, to), measured from `from`
    const bool from_inside = lab.of_vertex[static_cast<std::size_t>(from)] >= 0;
    const Index inside = from_inside ? from : to;
    const Index outside = from_inside ? to : from;
    const bool near_inside = from_inside == near_from;
    const auto key = std::make_pair(Edge{inside, outside}, near_inside);
    auto it = cut.find(key);
    if (it != cut.end()) return it->second;
    const Real t = regions[static_cast<std::size_t>(lab.of_vertex[static_cast<std::size_t>(inside)])].edge_fraction;
    const Index id = static_cast<Index>(ps.weight.size());
    ps.from_a.push_back(inside);
    ps.from_b.push_back(outside);
    ps.weight.push_back(near_inside ? t - strip : t + strip);
    colours.push_back(colour_of(near_inside ? inside : outside));
    cut.emplace(key, id);
    return id;
  };
  std::vector<Eigen::Vector3i> out_tris;
  out_tris.reserve(static_cast<std::size_t>(tris.cols()) + 64);
  for (Index t = 0; t < tris.cols(); ++t) {
    const int o = odd_corner(lab, tris, t);
    if (o < 0) {
      out_tris.emplace_back(tris(0, t), tris(1, t), tris(2, t));
      continue;
    }
    const Index O = tris(o, t), X = tris((o + 1) % 3, t), Y = tris((o + 2) % 3, t);
    const Index p1 = cut_vertex(O, X, true), p2 = cut_vertex(O, X, false);
    const Index q1 = cut_vertex(O, Y, true), q2 = cut_vertex(O, Y, false);
    out_tris.emplace_back(O, p1, q1);    // the odd vertex's side
    out_tris.emplace_back(p1, p2, q2);   // the strip
    out_tris.emplace_back(p1, q2, q1);
    out_tris.emplace_back(p2, X, Y);     // the other side
    out_tris.emplace_back(p2, Y, q2);
  }
  ps.triangles.resize(3, static_cast<Index>(out_tris.size()));
  for (std::size_t k = 0; k < out_tris.size(); ++k) ps.triangles.col(static_cast<Index>(k)) = out_tris[k].cast<Index>();
  ps.colours.resize(3, static_cast<Index>(colours.size()));
  for (std::size_t k = 0; k < colours.size(); ++k) ps.colours.col(static_cast<Index>(k)) = colours[k];
  return Status::success();
}

void painted_positions(const PaintedSurface& s, const Matrix3X& x, Matrix3X* out) {
  out->resize(3, s.n_vertices());
  for (Index k = 0; k < s.n_vertices(); ++k) {
    const Real w = s.weight[static_cast<std::size_t>(k)];
    out->col(k) = (1 - w) * x.col(s.from_a[static_cast<std::size_t>(k)]) + w * x.col(s.from_b[static_cast<std::size_t>(k)]);
  }
}

void apply_head_pose(const HeadPose& pose, const Eigen::Vector2d& centre, Matrix2X* points) {
  // on screen y points down, so a counter-clockwise rotation by a is [cos a, sin a; -sin a, cos a]
  const Real a = pose.roll_deg * kPi / 180.0;
  Eigen::Matrix2d R;
  R << std::cos(a), std::sin(a), -std::sin(a), std::cos(a);
  for (Index i = 0; i < points->cols(); ++i) {
    const Eigen::Vector2d p = points->col(i);
    points->col(i) = pose.scale * (R * (p - centre)) + centre + Eigen::Vector2d(pose.tx, pose.ty);
  }
}

HeadPose head_path(int k, int n, Real max_translation, Real max_rotation_deg) {
  HeadPose p;
  if (n < 2) return p;
  const Real s = static_cast<Real>(k) / static_cast<Real>(n - 1);
  const Real amp = std::sin(kPi * s);
  p.tx = max_translation * amp * std::cos(kPi * s * 0.75);
  p.ty = max_translation * amp * std::sin(kPi * s * 0.75);
  p.roll_deg = max_rotation_deg * amp;
  return p;
}

void degrade_image(cv::Mat* image, Real blur_sigma, Real noise_sigma, unsigned seed) {
  if (image->empty()) return;
  cv::Mat f;
  image->convertTo(f, CV_MAKETYPE(CV_64F, image->channels()));
  if (blur_sigma > 0) cv::GaussianBlur(f, f, cv::Size(0, 0), blur_sigma, blur_sigma, cv::BORDER_REPLICATE);
  if (noise_sigma > 0) {
    cv::Mat noise(f.size(), f.type());
    cv::RNG rng(seed);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, noise_sigma);
    f += noise;
  }
  f.convertTo(*image, CV_MAKETYPE(CV_8U, image->channels()));  // rounds and saturates
}

Real rms_error(const std::vector<Real>& a, const std::vector<Real>& b) {
  const std::size_t n = std::min(a.size(), b.size());
  if (n == 0) return 0;
  Real s = 0;
  for (std::size_t i = 0; i < n; ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(s / static_cast<Real>(n));
}

Real pearson_r(const std::vector<Real>& a, const std::vector<Real>& b) {
  const std::size_t n = std::min(a.size(), b.size());
  if (n < 2) return std::numeric_limits<Real>::quiet_NaN();
  Real ma = 0, mb = 0;
  for (std::size_t i = 0; i < n; ++i) {
    ma += a[i];
    mb += b[i];
  }
  ma /= static_cast<Real>(n);
  mb /= static_cast<Real>(n);
  Real sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  if (saa <= 1e-24 || sbb <= 1e-24) return std::numeric_limits<Real>::quiet_NaN();
  return sab / std::sqrt(saa * sbb);
}

}  // namespace physface
