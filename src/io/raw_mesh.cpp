// From a mesh as a file states it to a checked TriMesh: absurd values refused with the file's own
// vertex number, positions rounded to float (as every importer stores them, so results do not depend
// on the reader), coincident corners merged, then the topology checks of check_mesh.
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <unordered_map>

#include "physface/io/mesh_readers.h"

namespace physface {
namespace {

using Key = std::array<float, 3>;

struct KeyHash {
  std::size_t operator()(const Key& k) const {
    std::size_t h = 0;
    for (float c : k) h = h * 1000003u ^ std::hash<float>{}(c);
    return h;
  }
};

// a soup's vertices welded within q (a grid of cells of size q, neighbours searched): importers parse
// floats their own way, so copies of one corner can differ in the last bit
std::vector<Index> weld(const std::vector<Key>& keys, std::vector<Key>* unique) {
  const double q = 1e-5;
  using Cell = std::array<long long, 3>;
  std::map<Cell, std::vector<Index>> grid;
  // |coordinate| <= kMaxMeshCoordinate was checked, so the cell numbers fit in a long long
  auto cell_of = [&](const Key& k) {
    return Cell{std::llround(k[0] / q), std::llround(k[1] / q), std::llround(k[2] / q)};
  };
  std::vector<Index> id(keys.size());
  for (std::size_t v = 0; v < keys.size(); ++v) {
    const Key& k = keys[v];
    const Cell c = cell_of(k);
    Index best = -1;
    double best_d = 4 * q * q;
    for (long long dx = -1; dx <= 1; ++dx)
      for (long long dy = -1; dy <= 1; ++dy)
        for (long long dz = -1; dz <= 1; ++dz) {
          auto it = grid.find(Cell{c[0] + dx, c[1] + dy, c[2] + dz});
          if (it == grid.end()) continue;
          for (Index i : it->second) {
            double d = 0;
            for (int a = 0; a < 3; ++a) d += (double((*unique)[i][a]) - k[a]) * (double((*unique)[i][a]) - k[a]);
            if (d < best_d || (d == best_d && i < best)) { best_d = d; best = i; }
          }
        }
    if (best < 0) {
      unique->push_back(k);
      best = static_cast<Index>(unique->size() - 1);
      grid[c].push_back(best);
    }
    id[v] = best;
  }
  return id;
}

}  // namespace

Status finish_raw_mesh(const std::string& source, const RawMesh& raw, TriMesh* mesh, std::vector<std::string>& warnings) {
  if (raw.positions.empty() || raw.triangles.empty())
    return Status::error(source + ": the mesh is empty (" + std::to_string(raw.positions.size()) + " vertices, " +
                         std::to_string(raw.triangles.size()) + " triangles)");
  // Eigen's column indices are signed; a count beyond them is refused rather than wrapped
  if (raw.positions.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()) ||
      raw.triangles.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    return Status::error(source + ": too many vertices or triangles (" + std::to_string(raw.positions.size()) + ", " +
                         std::to_string(raw.triangles.size()) + ")");
  std::vector<Key> keys(raw.positions.size());
  for (std::size_t v = 0; v < raw.positions.size(); ++v) {
    for (int a = 0; a < 3; ++a) {
      const double c = raw.positions[v][static_cast<std::size_t>(a)];
      if (!std::isfinite(c))
        return Status::error(source + ": vertex " + std::to_string(v) + " has a NaN or infinite coordinate");
      if (std::abs(c) > kMaxMeshCoordinate)
        return Status::error(source + ": vertex " + std::to_string(v) + " has coordinate " + std::to_string(c) +
                             ", beyond the " + std::to_string(static_cast<long long>(kMaxMeshCoordinate)) + " mesh units a face can span");
      keys[v][static_cast<std::size_t>(a)] = static_cast<float>(c);
    }
  }
  for (std::size_t t = 0; t < raw.triangles.size(); ++t)
    for (std::int64_t c : raw.triangles[t])
      if (c < 0 || c >= static_cast<std::int64_t>(raw.positions.size()))
        return Status::error(source + ": triangle " + std::to_string(t) + " refers to vertex " + std::to_string(c) +
                             ", outside 0.." + std::to_string(raw.positions.size() - 1));

  std::vector<Key> verts;
  std::vector<Index> id;
  if (raw.weld_by_position) {
    id = weld(keys, &verts);
  } else {
    // every vertex row is kept, in file order (landmark ids are file positions); a corner refers to the
    // first vertex at its position, so a file's duplicated vertex does not tear the surface
    verts = keys;
    id.resize(keys.size());
    std::unordered_map<Key, Index, KeyHash> first;
    first.reserve(keys.size());
    for (std::size_t v = 0; v < keys.size(); ++v) id[v] = first.try_emplace(keys[v], static_cast<Index>(v)).first->second;
  }
  TriMesh out;
  out.vertices.resize(3, static_cast<Index>(verts.size()));
  for (std::size_t i = 0; i < verts.size(); ++i)
    out.vertices.col(static_cast<Index>(i)) = Vec3(verts[i][0], verts[i][1], verts[i][2]);
  out.triangles.resize(3, static_cast<Index>(raw.triangles.size()));
  for (std::size_t t = 0; t < raw.triangles.size(); ++t)
    for (int k = 0; k < 3; ++k)
      out.triangles(k, static_cast<Index>(t)) = id[static_cast<std::size_t>(raw.triangles[t][static_cast<std::size_t>(k)])];
  if (Status s = check_mesh(source, out, warnings); !s) return s;
  *mesh = std::move(out);
  return Status::success();
}

}  // namespace physface
