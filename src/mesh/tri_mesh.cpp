#include "physface/mesh/tri_mesh.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

namespace physface {

std::vector<MeshEdge> mesh_edges(const TriMesh& mesh) {
  // each directed half-edge (a -> b) of a counter-clockwise triangle belongs to the left side
  std::map<std::pair<Index, Index>, MeshEdge> edges;
  for (Index t = 0; t < mesh.n_triangles(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const Index a = mesh.triangles(k, t), b = mesh.triangles((k + 1) % 3, t);
      const auto key = std::minmax(a, b);
      auto [it, inserted] = edges.try_emplace({key.first, key.second}, MeshEdge{key.first, key.second, -1, -1});
      (void)inserted;
      if (a < b) it->second.left_tri = t; else it->second.right_tri = t;
    }
  }
  std::vector<MeshEdge> out;
  out.reserve(edges.size());
  for (const auto& [key, edge] : edges) out.push_back(edge);
  return out;
}

Matrix3X triangle_normals(const TriMesh& mesh, const Matrix3X& x) {
  Matrix3X n(3, mesh.n_triangles());
  for (Index t = 0; t < mesh.n_triangles(); ++t) {
    const Vec3 a = x.col(mesh.triangles(0, t)), b = x.col(mesh.triangles(1, t)), c = x.col(mesh.triangles(2, t));
    const Vec3 cr = (b - a).cross(c - a);
    const Real len = cr.norm();
    n.col(t) = len > 0 ? Vec3(cr / len) : Vec3::Zero();
  }
  return n;
}

Matrix3X vertex_normals(const TriMesh& mesh, const Matrix3X& x) {
  Matrix3X n = Matrix3X::Zero(3, x.cols());
  for (Index t = 0; t < mesh.n_triangles(); ++t) {
    const Index i = mesh.triangles(0, t), j = mesh.triangles(1, t), k = mesh.triangles(2, t);
    const Vec3 cr = (x.col(j) - x.col(i)).cross(x.col(k) - x.col(i));  // |cr| = 2 * area
    n.col(i) += cr;
    n.col(j) += cr;
    n.col(k) += cr;
  }
  for (Index v = 0; v < n.cols(); ++v) {
    const Real len = n.col(v).norm();
    if (len > 0) n.col(v) /= len;
  }
  return n;
}

EdgeStats edge_stats(const TriMesh& mesh) {
  EdgeStats s;
  const auto edges = mesh_edges(mesh);
  if (edges.empty()) return s;
  s.min = 1e300;
  for (const auto& e : edges) {
    const Real l = (mesh.vertices.col(e.a) - mesh.vertices.col(e.b)).norm();
    s.min = std::min(s.min, l);
    s.max = std::max(s.max, l);
    s.mean += l;
  }
  s.mean /= static_cast<Real>(edges.size());
  return s;
}

Status check_mesh(const std::string& source, TriMesh& mesh, std::vector<std::string>& warnings,
                  const MeshCheckOptions& options) {
  if (mesh.n_vertices() == 0 || mesh.n_triangles() == 0)
    return Status::error(source + ": the mesh is empty (" + std::to_string(mesh.n_vertices()) + " vertices, " +
                         std::to_string(mesh.n_triangles()) + " triangles)");
  for (Index v = 0; v < mesh.n_vertices(); ++v)
    if (!mesh.vertices.col(v).allFinite())
      return Status::error(source + ": vertex " + std::to_string(v) + " has a NaN or infinite coordinate");
  for (Index t = 0; t < mesh.n_triangles(); ++t)
    for (int k = 0; k < 3; ++k)
      if (mesh.triangles(k, t) < 0 || mesh.triangles(k, t) >= mesh.n_vertices())
        return Status::error(source + ": triangle " + std::to_string(t) + " refers to vertex " +
                             std::to_string(mesh.triangles(k, t)) + ", outside 0.." +
                             std::to_string(mesh.n_vertices() - 1));

  // degenerate (repeated vertex or zero area) and duplicate triangles
  const EdgeStats stats = edge_stats(mesh);
  const Real area_eps = 1e-12 * std::max<Real>(stats.mean * stats.mean, 1e-30);
  std::vector<Index> keep;
  std::set<std::array<Index, 3>> seen;
  int n_degenerate = 0, n_duplicate = 0;
  Index first_bad = -1;
  for (Index t = 0; t < mesh.n_triangles(); ++t) {
    const Index a = mesh.triangles(0, t), b = mesh.triangles(1, t), c = mesh.triangles(2, t);
    const Real area = 0.5 * (mesh.vertices.col(b) - mesh.vertices.col(a))
                                .cross(mesh.vertices.col(c) - mesh.vertices.col(a)).norm();
    if (a == b || b == c || a == c || area <= area_eps) {
      ++n_degenerate;
      if (first_bad < 0) first_bad = t;
      continue;
    }
    std::array<Index, 3> key{a, b, c};
    std::sort(key.begin(), key.end());
    if (!seen.insert(key).second) {
      ++n_duplicate;
      if (first_bad < 0) first_bad = t;
      continue;
    }
    keep.push_back(t);
  }
  if (n_degenerate + n_duplicate > 0) {
    std::ostringstream msg;
    msg << source << ": " << n_degenerate << " degenerate and " << n_duplicate << " duplicate triangle(s), first is triangle "
        << first_bad;
    if (!options.repair) return Status::error(msg.str());
    if (keep.empty()) return Status::error(msg.str() + "; nothing is left");
    Matrix3Xi kept(3, static_cast<Index>(keep.size()));
    for (std::size_t i = 0; i < keep.size(); ++i) kept.col(static_cast<Index>(i)) = mesh.triangles.col(keep[i]);
    mesh.triangles = kept;
    warnings.push_back(msg.str() + "; removed");
  }

  // non-manifold edges: more than two triangles on one edge
  std::map<std::pair<Index, Index>, int> edge_use;
  std::map<std::pair<Index, Index>, int> directed_use;
  for (Index t = 0; t < mesh.n_triangles(); ++t)
    for (int k = 0; k < 3; ++k) {
      const Index a = mesh.triangles(k, t), b = mesh.triangles((k + 1) % 3, t);
      const auto key = std::minmax(a, b);
      if (++edge_use[{key.first, key.second}] > 2)
        return Status::error(source + ": edge " + std::to_string(key.first) + "-" + std::to_string(key.second) +
                             " is shared by more than two triangles (non-manifold; triangle " + std::to_string(t) + ")");
      ++directed_use[{a, b}];
    }

  // inconsistent winding: a directed edge used twice. Repair by flood-filling orientation.
  bool consistent = true;
  for (const auto& [key, count] : directed_use)
    if (count > 1) { consistent = false; break; }
  if (!consistent) {
    if (!options.repair)
      return Status::error(source + ": triangles are not consistently wound (a directed edge is used twice)");
    const Index m = mesh.n_triangles();
    std::map<std::pair<Index, Index>, std::vector<Index>> edge_tris;
    for (Index t = 0; t < m; ++t)
      for (int k = 0; k < 3; ++k) {
        const auto key = std::minmax(mesh.triangles(k, t), mesh.triangles((k + 1) % 3, t));
        edge_tris[{key.first, key.second}].push_back(t);
      }
    std::vector<int> state(m, 0);  // 0 unvisited, 1 kept, 2 flipped
    auto has_directed = [&](Index t, Index a, Index b) {
      for (int k = 0; k < 3; ++k)
        if (mesh.triangles(k, t) == a && mesh.triangles((k + 1) % 3, t) == b) return true;
      return false;
    };
    int flipped = 0;
    for (Index seed = 0; seed < m; ++seed) {
      if (state[seed]) continue;
      state[seed] = 1;
      std::vector<Index> stack{seed};
      while (!stack.empty()) {
        const Index t = stack.back();
        stack.pop_back();
        for (int k = 0; k < 3; ++k) {
          const Index a = mesh.triangles(k, t), b = mesh.triangles((k + 1) % 3, t);
          const auto key = std::minmax(a, b);
          for (Index u : edge_tris[{key.first, key.second}]) {
            if (u == t) continue;
            const bool same_direction = has_directed(u, a, b);
            if (!state[u]) {
              if (same_direction) { std::swap(mesh.triangles(1, u), mesh.triangles(2, u)); ++flipped; state[u] = 2; }
              else state[u] = 1;
              stack.push_back(u);
            } else if (same_direction) {
              return Status::error(source + ": the surface is not orientable near edge " + std::to_string(key.first) +
                                   "-" + std::to_string(key.second));
            }
          }
        }
      }
    }
    warnings.push_back(source + ": " + std::to_string(flipped) + " triangle(s) had inconsistent winding; flipped");
  }
  return Status::success();
}

TriMesh subdivide_midpoint(const TriMesh& mesh) {
  TriMesh out;
  std::map<std::pair<Index, Index>, Index> mid;
  std::vector<Vec3> verts;
  for (Index v = 0; v < mesh.n_vertices(); ++v) verts.push_back(mesh.vertices.col(v));
  out.midpoint_of = mesh.midpoint_of;
  out.midpoint_of.resize(static_cast<std::size_t>(mesh.n_vertices()), {-1, -1});
  auto midpoint = [&](Index a, Index b) {
    const auto key = std::minmax(a, b);
    auto it = mid.find({key.first, key.second});
    if (it != mid.end()) return it->second;
    verts.push_back(0.5 * (mesh.vertices.col(a) + mesh.vertices.col(b)));
    out.midpoint_of.push_back({key.first, key.second});
    const Index id = static_cast<Index>(verts.size() - 1);
    mid[{key.first, key.second}] = id;
    return id;
  };
  out.triangles.resize(3, 4 * mesh.n_triangles());
  for (Index t = 0; t < mesh.n_triangles(); ++t) {
    const Index a = mesh.triangles(0, t), b = mesh.triangles(1, t), c = mesh.triangles(2, t);
    const Index ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
    out.triangles.col(4 * t + 0) << a, ab, ca;
    out.triangles.col(4 * t + 1) << ab, b, bc;
    out.triangles.col(4 * t + 2) << ca, bc, c;
    out.triangles.col(4 * t + 3) << ab, bc, ca;
  }
  out.vertices.resize(3, static_cast<Index>(verts.size()));
  for (std::size_t i = 0; i < verts.size(); ++i) out.vertices.col(static_cast<Index>(i)) = verts[i];
  return out;
}

std::vector<Index> subdivision_order(const TriMesh& mesh) {
  const auto& parents = mesh.midpoint_of;
  const auto n = static_cast<Index>(parents.size());
  std::vector<char> placed(static_cast<std::size_t>(n), 0);
  for (Index v = 0; v < n; ++v) placed[v] = parents[v][0] < 0;
  std::vector<Index> order;
  for (bool grew = true; grew;) {  // level by level (the renumbering may put a child before a parent)
    grew = false;
    for (Index v = 0; v < n; ++v) {
      const auto& [a, b] = parents[v];
      if (placed[v] || !placed[a] || !placed[b]) continue;
      order.push_back(v);
      placed[v] = 1, grew = true;
    }
  }
  return order;
}

namespace {

// 63-bit Morton (Z-order) code of p within [lo, lo + extent]: 21 bits per axis, interleaved
std::uint64_t morton(const Vec3& p, const Vec3& lo, const Vec3& extent) {
  auto spread = [](std::uint64_t v) {  // 21 bits -> every third of 63
    v &= 0x1fffff;
    v = (v | v << 32) & 0x1f00000000ffffULL;
    v = (v | v << 16) & 0x1f0000ff0000ffULL;
    v = (v | v << 8) & 0x100f00f00f00f00fULL;
    v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
    v = (v | v << 2) & 0x1249249249249249ULL;
    return v;
  };
  std::uint64_t code = 0;
  for (int a = 0; a < 3; ++a) {
    const Real t = extent[a] > 0 ? (p[a] - lo[a]) / extent[a] : 0.0;
    code |= spread(static_cast<std::uint64_t>(std::clamp(t, 0.0, 1.0) * 2097151.0)) << a;
  }
  return code;
}

}  // namespace

TriMesh reorder_for_locality(const TriMesh& mesh, Index keep_first) {
  const Index nv = mesh.n_vertices(), nt = mesh.n_triangles();
  keep_first = std::clamp<Index>(keep_first, 0, nv);
  const Vec3 lo = mesh.vertices.rowwise().minCoeff(), extent = mesh.vertices.rowwise().maxCoeff() - lo;
  // the two sides of the median x first (where the parallel force split cuts the lattice), each
  // along the Morton curve
  std::vector<Real> xs;
  for (Index v = keep_first; v < nv; ++v) xs.push_back(mesh.vertices(0, v));
  Real mid_x = 0;
  if (!xs.empty()) {
    std::nth_element(xs.begin(), xs.begin() + static_cast<std::ptrdiff_t>(xs.size() / 2), xs.end());
    mid_x = xs[xs.size() / 2];
  }
  // within each side, the slab next to the cut (two mean edge lengths wide) lies next to the other
  // side: the terms across the cut then touch a few contiguous ranges of nodes, not blocks all
  // over the side (their output waits for the cut and ran ~5x slower per node when scattered)
  Real edge = 0;
  for (Index t = 0; t < nt; ++t)
    for (int c = 0; c < 3; ++c)
      edge += (mesh.vertices.col(mesh.triangles(c, t)) - mesh.vertices.col(mesh.triangles((c + 1) % 3, t))).norm();
  const Real band = nt > 0 ? 2.0 * edge / (3.0 * static_cast<Real>(nt)) : 0.0;
  auto code = [&](const Vec3& p) {
    const bool right = p.x() >= mid_x, near = std::abs(p.x() - mid_x) < band;
    return (static_cast<std::uint64_t>(right) << 63) | (static_cast<std::uint64_t>(near != right) << 62) |
           morton(p, lo, extent) >> 1;
  };
  std::vector<std::pair<std::uint64_t, Index>> key;
  for (Index v = keep_first; v < nv; ++v) key.push_back({code(mesh.vertices.col(v)), v});
  std::sort(key.begin(), key.end());
  std::vector<Index> new_id(static_cast<std::size_t>(nv));
  TriMesh out;
  out.vertices.resize(3, nv);
  for (Index v = 0; v < keep_first; ++v) new_id[v] = v, out.vertices.col(v) = mesh.vertices.col(v);
  for (std::size_t k = 0; k < key.size(); ++k) {
    const Index v = keep_first + static_cast<Index>(k);
    new_id[key[k].second] = v;
    out.vertices.col(v) = mesh.vertices.col(key[k].second);
  }
  if (!mesh.midpoint_of.empty()) {
    out.midpoint_of.assign(static_cast<std::size_t>(nv), {-1, -1});
    for (Index v = 0; v < nv; ++v) {
      const auto& [a, b] = mesh.midpoint_of[v];
      if (a >= 0) out.midpoint_of[new_id[v]] = {new_id[a], new_id[b]};
    }
  }
  std::vector<std::pair<std::uint64_t, Index>> tkey(static_cast<std::size_t>(nt));
  for (Index t = 0; t < nt; ++t) {
    const Vec3 c = (mesh.vertices.col(mesh.triangles(0, t)) + mesh.vertices.col(mesh.triangles(1, t)) +
                    mesh.vertices.col(mesh.triangles(2, t))) / 3.0;
    tkey[t] = {code(c), t};
  }
  std::sort(tkey.begin(), tkey.end());
  out.triangles.resize(3, nt);
  for (Index t = 0; t < nt; ++t)
    for (int c = 0; c < 3; ++c) out.triangles(c, t) = new_id[mesh.triangles(c, tkey[t].second)];
  return out;
}

}  // namespace physface
