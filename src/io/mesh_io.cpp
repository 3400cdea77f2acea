#include "physface/io/mesh_io.h"
#include "physface/io/temporary_file.h"

#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>
#include <unistd.h>

namespace physface {

namespace fs = std::filesystem;

std::string asset_dir() {
  if (const char* env = std::getenv("PHYSFACE_ASSETS"); env && *env) return env;
  return PHYSFACE_ASSET_DIR;
}

namespace {

using Key = std::array<float, 3>;

std::string lower_ext(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  for (auto& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return ext;
}

// positions of an OBJ file's `v` lines, in order, as assimp's floats
Status obj_vertex_order(const std::string& path, std::vector<Key>* out) {
  std::ifstream in(path);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.size() < 2 || line[0] != 'v' || (line[1] != ' ' && line[1] != '\t')) continue;
    // strtod, unlike operator>>, reads "nan" and "inf", so those are reported as such
    const char* p = line.c_str() + 2;
    char* end = nullptr;
    double xyz[3];
    for (double& c : xyz) {
      c = std::strtod(p, &end);
      if (end == p) return Status::error(path + ":" + std::to_string(line_no) + ": malformed vertex line");
      p = end;
    }
    const double x = xyz[0], y = xyz[1], z = xyz[2];
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
      return Status::error(path + ":" + std::to_string(line_no) + ": vertex " + std::to_string(out->size()) +
                           " has a NaN or infinite coordinate");
    out->push_back({static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)});
  }
  return Status::success();
}

}  // namespace

Status read_mesh(const std::string& path, TriMesh* mesh, std::vector<std::string>& warnings) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return Status::error(path + ": no such file");
  if (fs::is_directory(path, ec)) return Status::error(path + ": is a directory, not a mesh file");
  if (std::ifstream probe(path); !probe) return Status::error(path + ": cannot be opened for reading");

  const std::string ext = lower_ext(path);
  std::vector<Key> file_order;
  if (ext == ".obj") {
    if (Status s = obj_vertex_order(path, &file_order); !s) return s;
  }

  Assimp::Importer importer;
  // no vertex joining: we weld by position ourselves to keep the file's vertex order
  const aiScene* scene = importer.ReadFile(path, aiProcess_Triangulate | aiProcess_SortByPType);
  if (!scene || !scene->mRootNode)
    return Status::error(path + ": not a mesh assimp can read (" + std::string(importer.GetErrorString()) + ")");
  // assimp parses floats its own way, so match positions to the file's `v` lines within a tolerance
  // (a grid of cells of size q, neighbours searched), and weld the other formats the same way
  const double q = 1e-5;
  using Cell = std::array<long long, 3>;
  std::map<Cell, std::vector<Index>> grid;
  std::vector<Key> verts;
  auto cell_of = [&](const Key& k) {
    return Cell{std::llround(k[0] / q), std::llround(k[1] / q), std::llround(k[2] / q)};
  };
  auto find = [&](const Key& k) -> Index {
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
            for (int a = 0; a < 3; ++a) d += (double(verts[i][a]) - k[a]) * (double(verts[i][a]) - k[a]);
            if (d < best_d || (d == best_d && i < best)) { best_d = d; best = i; }
          }
        }
    return best;
  };
  auto add = [&](const Key& k) {
    verts.push_back(k);
    grid[cell_of(k)].push_back(static_cast<Index>(verts.size() - 1));
  };
  for (const Key& k : file_order)
    add(k);  // keep every `v` line, duplicates included, in file order
  std::vector<Eigen::Vector3i> tris;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* am = scene->mMeshes[m];
    if (!(am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    std::vector<Index> local(am->mNumVertices);
    for (unsigned v = 0; v < am->mNumVertices; ++v) {
      const aiVector3D& p = am->mVertices[v];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
        return Status::error(path + ": vertex " + std::to_string(v) + " of mesh " + std::to_string(m) +
                             " has a NaN or infinite coordinate");
      const Key key{p.x, p.y, p.z};
      Index id = find(key);
      if (id < 0) {
        if (!file_order.empty())
          return Status::error(path + ": assimp produced a vertex that matches no `v` line of the file");
        add(key);
        id = static_cast<Index>(verts.size() - 1);
      }
      local[v] = id;
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices != 3) continue;
      tris.emplace_back(local[face.mIndices[0]], local[face.mIndices[1]], local[face.mIndices[2]]);
    }
  }
  TriMesh out;
  out.vertices.resize(3, static_cast<Index>(verts.size()));
  for (std::size_t i = 0; i < verts.size(); ++i)
    out.vertices.col(static_cast<Index>(i)) = Vec3(verts[i][0], verts[i][1], verts[i][2]);
  out.triangles.resize(3, static_cast<Index>(tris.size()));
  for (std::size_t t = 0; t < tris.size(); ++t) out.triangles.col(static_cast<Index>(t)) = tris[t];
  if (Status s = check_mesh(path, out, warnings); !s) return s;
  *mesh = std::move(out);
  return Status::success();
}

std::vector<std::string> mesh_output_extensions() { return {".obj", ".ply", ".stl"}; }

Status write_mesh(const std::string& path, const Matrix3X& vertices, const Matrix3Xi& triangles) {
  const std::string ext = lower_ext(path);
  std::string format;
  if (ext == ".obj") format = "objnomtl";
  else if (ext == ".ply") format = "ply";
  else if (ext == ".stl") format = "stl";
  else return Status::error(path + ": unknown mesh format '" + ext + "' (use .obj, .ply or .stl)");
  if (!vertices.allFinite()) return Status::error(path + ": refusing to write a mesh with NaN or infinite positions");
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return Status::error(path + ": the directory " + dir.string() + " does not exist");
  if (access(dir.c_str(), W_OK) != 0) return Status::error(path + ": the directory " + dir.string() + " is not writable");

  const fs::path tmp = temporary_sibling(target, ext);
  auto finish = [&]() -> Status {
    std::error_code rc;
    fs::rename(tmp, target, rc);
    if (rc) {
      fs::remove(tmp, rc);
      return Status::error(path + ": could not move the finished file into place (" + rc.message() + ")");
    }
    return Status::success();
  };
  if (ext == ".obj") {
    // assimp 5.2's OBJ exporter renumbers vertices in first-use order, which would break landmark
    // ids; OBJ is simple enough to write directly in the mesh's own order
    {
      std::ofstream out(tmp);
      out << "# written by physface\n" << std::setprecision(9);
      for (Index v = 0; v < vertices.cols(); ++v)
        out << "v " << vertices(0, v) << " " << vertices(1, v) << " " << vertices(2, v) << "\n";
      for (Index t = 0; t < triangles.cols(); ++t)
        out << "f " << triangles(0, t) + 1 << " " << triangles(1, t) + 1 << " " << triangles(2, t) + 1 << "\n";
      if (!out) {
        fs::remove(tmp, ec);
        return Status::error(path + ": writing failed");
      }
    }
    return finish();
  }
  aiScene scene;
  scene.mRootNode = new aiNode();
  scene.mMaterials = new aiMaterial*[1]{new aiMaterial()};
  scene.mNumMaterials = 1;
  scene.mMeshes = new aiMesh*[1]{new aiMesh()};
  scene.mNumMeshes = 1;
  scene.mRootNode->mMeshes = new unsigned[1]{0};
  scene.mRootNode->mNumMeshes = 1;
  aiMesh* mesh = scene.mMeshes[0];
  mesh->mMaterialIndex = 0;
  mesh->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  mesh->mNumVertices = static_cast<unsigned>(vertices.cols());
  mesh->mVertices = new aiVector3D[mesh->mNumVertices];
  for (Index v = 0; v < vertices.cols(); ++v)
    mesh->mVertices[v] = aiVector3D(static_cast<float>(vertices(0, v)), static_cast<float>(vertices(1, v)),
                                    static_cast<float>(vertices(2, v)));
  mesh->mNumFaces = static_cast<unsigned>(triangles.cols());
  mesh->mFaces = new aiFace[mesh->mNumFaces];
  for (Index t = 0; t < triangles.cols(); ++t) {
    aiFace& face = mesh->mFaces[t];
    face.mNumIndices = 3;
    face.mIndices = new unsigned[3];
    for (int k = 0; k < 3; ++k) face.mIndices[k] = static_cast<unsigned>(triangles(k, t));
  }
  Assimp::Exporter exporter;
  if (exporter.Export(&scene, format, tmp.string()) != AI_SUCCESS) {
    fs::remove(tmp, ec);
    return Status::error(path + ": assimp could not write the mesh (" + std::string(exporter.GetErrorString()) + ")");
  }
  return finish();
}

}  // namespace physface
