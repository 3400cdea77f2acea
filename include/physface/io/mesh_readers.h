#pragma once
// Strict readers for the mesh formats a user's face arrives in (PLY and OBJ), written so that a hostile
// file cannot crash, hang or exhaust the process: every count is checked against the bytes that remain,
// every index against the vertices that exist, and all size arithmetic is checked. No assimp here, so
// the readers also build into the fuzz harness (fuzz/).
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "physface/core/status.h"
#include "physface/mesh/tri_mesh.h"

namespace physface {

/// A mesh as the file states it: positions in file order and triangles (polygons fan-split) by the
/// file's 0-based vertex numbers, not yet checked against each other.
struct RawMesh {
  std::vector<std::array<double, 3>> positions;
  std::vector<std::array<std::int64_t, 3>> triangles;
  // a triangle soup (STL, some assimp formats): coincident positions are one vertex
  bool weld_by_position = false;
};

/// Coordinates beyond this (in the mesh's own units) are refused as absurd: a face is centimetres
/// to metres across, and beyond it position arithmetic loses the precision the solver needs.
inline constexpr double kMaxMeshCoordinate = 1e6;

/// Parses a PLY file's bytes (ascii, binary_little_endian, binary_big_endian 1.0). `source` names the
/// file in messages, which give the line (ascii) or byte offset (binary) and the element number.
Status parse_ply(std::string_view bytes, const std::string& source, RawMesh* mesh);

/// Parses an OBJ file's text: `v` and `f` statements (`f` corners as i, i/t, i//n or i/t/n, negative
/// indices relative); other statements are ignored. Numbers must be whole tokens ("7.1C3" is refused).
Status parse_obj(std::string_view bytes, const std::string& source, RawMesh* mesh);

/// Checks a RawMesh (finite coordinates within kMaxMeshCoordinate, indices in range), rounds the
/// positions to float as every importer stores them, merges coincident corners (a triangle corner
/// refers to the first vertex at its position; a soup is welded), and runs check_mesh.
Status finish_raw_mesh(const std::string& source, const RawMesh& raw, TriMesh* mesh,
                       std::vector<std::string>& warnings);

}  // namespace physface
