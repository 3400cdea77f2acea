#pragma once
// A triangulated surface: vertex positions (3 x n) and triangles (3 x m, counter-clockwise seen
// from outside). Vertex order is the file's order and is kept on every output.
#include <array>
#include <string>
#include <vector>

#include "physface/core/status.h"
#include "physface/core/types.h"

namespace physface {

struct TriMesh {
  Matrix3X vertices;   // (3 x n_vertices)
  Matrix3Xi triangles; // (3 x n_triangles), 0-based vertex ids
  // a subdivided mesh's provenance: per vertex the two vertices whose midpoint it was made as
  // ({-1, -1} for the input's own vertices); empty for a mesh that was never subdivided. Vertex
  // sets given on the input (the jaw region) extend through it to the refined surface.
  std::vector<std::array<Index, 2>> midpoint_of;

  Index n_vertices() const { return static_cast<Index>(vertices.cols()); }
  Index n_triangles() const { return static_cast<Index>(triangles.cols()); }
};

/// An undirected edge (a < b) with the triangles on either side (-1 when on the boundary).
struct MeshEdge {
  Index a, b;
  Index left_tri, right_tri;
};

/// All edges of the mesh, sorted by (a, b).
std::vector<MeshEdge> mesh_edges(const TriMesh& mesh);

/// Area-weighted unit vertex normals (3 x n); outward for counter-clockwise winding.
Matrix3X vertex_normals(const TriMesh& mesh, const Matrix3X& positions);

/// Unit normal of each triangle (3 x m).
Matrix3X triangle_normals(const TriMesh& mesh, const Matrix3X& positions);

struct MeshCheckOptions {
  bool repair = true;  // drop degenerate/duplicate triangles and fix winding where unambiguous
};

/// Validates a mesh read from `source` (named in messages): empty, NaN/Inf coordinates,
/// out-of-range ids, degenerate or duplicate triangles, non-manifold edges, inconsistent winding.
/// Repairs what is unambiguous (warnings appended to `warnings`) and fails on the rest.
Status check_mesh(const std::string& source, TriMesh& mesh, std::vector<std::string>& warnings,
                  const MeshCheckOptions& options = {});

/// Edge lengths summary, used by scenes to pick defaults and by `info`.
struct EdgeStats {
  Real min = 0, mean = 0, max = 0;
};
EdgeStats edge_stats(const TriMesh& mesh);

/// Midpoint subdivision (each triangle into four); keeps the original vertices first, in order,
/// and records each new vertex's edge in midpoint_of.
TriMesh subdivide_midpoint(const TriMesh& mesh);

/// The vertices made by subdivision (midpoint_of[v][0] >= 0), each after its two parents: one pass
/// in this order carries per-vertex data from the input's vertices to every refined one.
std::vector<Index> subdivision_order(const TriMesh& mesh);

/// The same surface renumbered for memory locality: the vertices from keep_first on (the earlier
/// ones keep their ids, which landmarks and muscle files refer to) and all triangles, those with
/// x below the median first, each side along a Morton curve with the slab next to the median
/// (two mean edge lengths) at the side's end nearest the other side. The parallel force evaluation
/// cuts the lattice at its median x; after this each thread's nodes fill whole cache lines and the
/// terms across the cut touch a few contiguous ranges.
TriMesh reorder_for_locality(const TriMesh& mesh, Index keep_first);

}  // namespace physface
