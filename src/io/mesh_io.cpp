#include "physface/io/mesh_io.h"
#include "physface/io/temporary_file.h"
#include "physface/io/mesh_readers.h"

#include "assimp_import.h"

#include <assimp/Exporter.hpp>
#include <assimp/scene.h>

#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <fstream>
#include <iomanip>
#include <unistd.h>

namespace physface {

namespace fs = std::filesystem;

std::string asset_dir() {
  if (const char* env = std::getenv("PHYSFACE_ASSETS"); env && *env) return env;
  return PHYSFACE_ASSET_DIR;
}

namespace {

std::string lower_ext(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  for (auto& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return ext;
}

// larger than any face mesh (the refine-3 face is ~5 MB as OBJ); a bound on what is read into memory
constexpr std::uintmax_t kMaxMeshFileBytes = std::uintmax_t{1} << 30;

// assimp's time limit: generous for a big valid file, short against a reader that loops
double import_time_limit(std::uintmax_t bytes) { return 10.0 + static_cast<double>(bytes) / 10e6; }

}  // namespace

Status read_mesh(const std::string& path, TriMesh* mesh, std::vector<std::string>& warnings) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return Status::error(path + ": no such file");
  if (fs::is_directory(path, ec)) return Status::error(path + ": is a directory, not a mesh file");
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) return Status::error(path + ": cannot be read (" + ec.message() + ")");
  if (size > kMaxMeshFileBytes)
    return Status::error(path + ": " + std::to_string(size >> 20) + " MiB, larger than the 1024 MiB a mesh file may be");

  const std::string ext = lower_ext(path);
  RawMesh raw;
  if (ext == ".obj" || ext == ".ply") {
    // the formats a user's face comes in are read by our own strict readers, never by assimp, whose
    // PLY reader aborts, crashes and loops on malformed files
    std::ifstream in(path, std::ios::binary);
    if (!in) return Status::error(path + ": cannot be opened for reading");
    std::string bytes(static_cast<std::size_t>(size), '\0');
    if (!in.read(bytes.data(), static_cast<std::streamsize>(size)))
      return Status::error(path + ": could not be read to its end");
    const Status s = ext == ".obj" ? parse_obj(bytes, path, &raw) : parse_ply(bytes, path, &raw);
    if (!s) return s;
  } else {
    if (std::ifstream probe(path); !probe) return Status::error(path + ": cannot be opened for reading");
    if (Status s = import_with_assimp(path, import_time_limit(size), &raw); !s) return s;
  }
  return finish_raw_mesh(path, raw, mesh, warnings);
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
    // ids; OBJ is simple enough to write directly in the mesh's own order, with 17 significant
    // digits so a written equilibrium reads back as the same doubles (regression comparisons)
    std::ostringstream out;
    out << "# written by physface\n" << std::setprecision(17);
    for (Index v = 0; v < vertices.cols(); ++v)
      out << "v " << vertices(0, v) << " " << vertices(1, v) << " " << vertices(2, v) << "\n";
    for (Index t = 0; t < triangles.cols(); ++t)
      out << "f " << triangles(0, t) + 1 << " " << triangles(1, t) + 1 << " " << triangles(2, t) + 1 << "\n";
    return write_file_atomically(path, out.str());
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
