#pragma once
// Surface meshes in and out. OBJ and PLY are read by the strict readers of mesh_readers.h, every other
// format by assimp in a child process with a time limit. Vertex order is the file's (for OBJ and PLY
// its vertex rows; for soups such as STL the first appearance), so landmark ids stay valid.
#include <string>
#include <vector>

#include "physface/core/status.h"
#include "physface/mesh/tri_mesh.h"

namespace physface {

/// Reads and validates a triangulated surface (OBJ, PLY; STL, glTF, ... anything assimp reads).
/// A malformed file of any format gives one error naming the file and the problem, never a crash
/// or a hang. Warnings about repairs are appended to `warnings`.
Status read_mesh(const std::string& path, TriMesh* mesh, std::vector<std::string>& warnings);

/// Writes positions with the mesh's triangles through assimp's exporter; the format follows the
/// extension (.obj, .ply, .stl). Written to a temporary file and renamed, so a failure leaves no file.
Status write_mesh(const std::string& path, const Matrix3X& vertices, const Matrix3Xi& triangles);

/// Exporter format ids for the extensions write_mesh accepts.
std::vector<std::string> mesh_output_extensions();

/// The directory the program reads its data from: $PHYSFACE_ASSETS, else the source tree's assets/.
std::string asset_dir();

}  // namespace physface
