// The strict PLY and OBJ readers and the sandboxed assimp import: valid files load exactly as assimp
// loads them, hostile files give one error naming the file and the problem, and assimp's own crashes
// and hangs stay in its child process.
#include <gtest/gtest.h>

#include <assimp/Importer.hpp>
#include <assimp/scene.h>

#include <bit>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <algorithm>
#include <sstream>

#include "io/assimp_import.h"
#include "physface/io/mesh_io.h"
#include "physface/io/mesh_readers.h"
#include "support/cli.h"

namespace physface {
namespace {

namespace fs = std::filesystem;

std::string tmp_path(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "physface_mesh_readers_test";
  fs::create_directories(dir);
  return (dir / name).string();
}

std::string write_bytes(const std::string& name, const std::string& bytes) {
  const std::string p = tmp_path(name);
  std::ofstream(p, std::ios::binary) << bytes;
  return p;
}

const std::string kFace = std::string(PHYSFACE_ASSET_DIR) + "/faces/mediapipe_canonical_face_model_open.obj";

TriMesh load(const std::string& path) {
  TriMesh m;
  std::vector<std::string> w;
  const Status s = read_mesh(path, &m, w);
  EXPECT_TRUE(s.ok) << s.message;
  return m;
}

Status load_status(const std::string& path) {
  TriMesh m;
  std::vector<std::string> w;
  return read_mesh(path, &m, w);
}

// the default face as a PLY in the given encoding, written here byte by byte (with an extra vertex
// property and an extra element, which a reader must skip)
std::string face_as_ply(const TriMesh& m, const std::string& format) {
  std::ostringstream out;
  out << "ply\nformat " << format << " 1.0\ncomment made by the test\nelement vertex " << m.n_vertices()
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nelement face " << m.n_triangles()
      << "\nproperty list uchar int vertex_indices\nelement note 1\nproperty short tag\nend_header\n";
  const bool big = format == "binary_big_endian";
  auto put = [&](auto value) {
    char raw[sizeof value];
    std::memcpy(raw, &value, sizeof value);
    if (big) std::reverse(raw, raw + sizeof value);
    out.write(raw, sizeof value);
  };
  out.precision(9);
  for (Index v = 0; v < m.n_vertices(); ++v) {
    const float x = static_cast<float>(m.vertices(0, v)), y = static_cast<float>(m.vertices(1, v)),
                z = static_cast<float>(m.vertices(2, v));
    if (format == "ascii") out << x << " " << y << " " << z << " 7\n";
    else { put(x); put(y); put(z); put(std::uint8_t{7}); }
  }
  for (Index t = 0; t < m.n_triangles(); ++t) {
    if (format == "ascii") out << "3 " << m.triangles(0, t) << " " << m.triangles(1, t) << " " << m.triangles(2, t) << "\n";
    else {
      put(std::uint8_t{3});
      for (int k = 0; k < 3; ++k) put(static_cast<std::int32_t>(m.triangles(k, t)));
    }
  }
  if (format == "ascii") out << "-5\n";
  else put(std::int16_t{-5});
  return out.str();
}

class PlyEncodings : public ::testing::TestWithParam<std::string> {};

TEST_P(PlyEncodings, LoadTheSameFaceAsTheObj) {
  const TriMesh obj = load(kFace);
  const TriMesh ply = load(write_bytes("face_" + GetParam() + ".ply", face_as_ply(obj, GetParam())));
  ASSERT_EQ(ply.n_vertices(), obj.n_vertices());
  ASSERT_EQ(ply.n_triangles(), obj.n_triangles());
  EXPECT_EQ((ply.vertices - obj.vertices).cwiseAbs().maxCoeff(), 0.0);  // float in, float out
  EXPECT_TRUE(ply.triangles == obj.triangles);
}

INSTANTIATE_TEST_SUITE_P(Formats, PlyEncodings, ::testing::Values("ascii", "binary_little_endian", "binary_big_endian"));

// "loads exactly as today": the positions assimp reads, in the file's order, and the same triangles
TEST(MeshReaders, AgreeWithAssimpOnTheAssets) {
  const std::string ply = tmp_path("assimp_written.ply");
  ASSERT_TRUE(write_mesh(ply, load(kFace).vertices, load(kFace).triangles).ok);
  for (const std::string& path : {kFace, std::string(PHYSFACE_ASSET_DIR) + "/faces/mediapipe_canonical_face_model.obj", ply}) {
    SCOPED_TRACE(path);
    const TriMesh ours = load(path);
    Assimp::Importer importer;
    const aiScene* scene = importer.ReadFile(path, 0);
    ASSERT_TRUE(scene && scene->mNumMeshes == 1);
    const aiMesh* am = scene->mMeshes[0];
    // assimp may split vertices per corner and parses numbers its own way (a float's last bit can
    // differ); map each of its corners to our nearest vertex, which must be within 1e-6
    auto ours_at = [&](const aiVector3D& p) {
      Index best = -1;
      double best_d = 1e-12;
      for (Index v = 0; v < ours.n_vertices(); ++v) {
        const double d = (ours.vertices.col(v) - Vec3(p.x, p.y, p.z)).squaredNorm();
        if (d < best_d) { best_d = d; best = v; }
      }
      return best;
    };
    std::set<std::array<Index, 3>> theirs, mine;
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      std::array<Index, 3> t{};
      for (int k = 0; k < 3; ++k) {
        const Index v = ours_at(am->mVertices[am->mFaces[f].mIndices[k]]);
        ASSERT_GE(v, 0) << "assimp's corner position is not one of ours";
        t[static_cast<std::size_t>(k)] = v;
      }
      std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
      theirs.insert(t);
    }
    for (Index t = 0; t < ours.n_triangles(); ++t) {
      std::array<Index, 3> tri{ours.triangles(0, t), ours.triangles(1, t), ours.triangles(2, t)};
      std::rotate(tri.begin(), std::min_element(tri.begin(), tri.end()), tri.end());
      mine.insert(tri);
    }
    EXPECT_EQ(mine, theirs);
  }
}

TEST(ObjReader, ReadsCornerFormsNegativeIndicesPolygonsAndWindowsLineEnds) {
  const TriMesh m = load(write_bytes("forms.obj",
                                     "# a unit square as a quad, and a triangle by relative indices\r\n"
                                     "o square\r\nv 0 0 0\r\nv 1 0 0\r\nvt 0 0\r\nvn 0 0 1\r\nv 1 1 0\r\nv 0 1 0 1.0\r\n"
                                     "f 1/1/1 2/1/1 3//1 4\r\nv 2 1 0 0.5 0.5 0.5\r\nf -5 -1 -4\r\nusemtl skin\r\ns off\r\n"));
  EXPECT_EQ(m.n_vertices(), 5);
  ASSERT_EQ(m.n_triangles(), 3);  // the quad as a fan of two, and the triangle
  EXPECT_EQ(m.triangles.col(0), Eigen::Vector3i(0, 1, 2));
  EXPECT_EQ(m.triangles.col(1), Eigen::Vector3i(0, 2, 3));
}

// each hostile text and the words its error must hold (besides the file's path)
struct Hostile {
  const char* name;
  const char* text;
  const char* says;
};

class HostileFiles : public ::testing::TestWithParam<Hostile> {};

TEST_P(HostileFiles, GiveOneErrorNamingTheFileAndTheProblem) {
  const Hostile& h = GetParam();
  const std::string path = write_bytes(h.name, h.text);
  const Status s = load_status(path);
  ASSERT_FALSE(s.ok);
  EXPECT_EQ(s.message.rfind(path, 0), 0u) << s.message;
  EXPECT_NE(s.message.find(h.says), std::string::npos) << s.message;
  EXPECT_EQ(s.message.find('\n'), std::string::npos) << s.message;
}

const char* kTri = "3 0 1 2\n";
const std::string kPlyHead = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                             "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
const std::string kPlyOk = kPlyHead + "0 0 0\n1 0 0\n0 1 0\n" + kTri;
const std::string kMore = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
                          "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
const std::string kHuge = "ply\nformat binary_little_endian 1.0\nelement vertex 18446744073709551615\nproperty float x\n"
                          "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
const std::string kPlyNan = kPlyHead + "0 0 0\n1 nan 0\n0 1 0\n" + kTri;
const std::string kPlyFar = kPlyHead + "0 0 0\n1 0 0\n0 1e30 0\n" + kTri;
const std::string kPlyIndex = kPlyHead + "0 0 0\n1 0 0\n0 1 0\n3 0 1 454761243\n";
const std::string kPlyTrailing = kPlyOk + "3 0 1 2\n";
const std::string kPlyCount = kPlyHead + "0 0 0\n1 0 0\n0 1 0\n300 0 1 2\n";

INSTANTIATE_TEST_SUITE_P(
    Cases, HostileFiles,
    ::testing::Values(
        Hostile{"letter.obj", "v 0 0 0\nv 1 0 0\nv -0.478306 0.295766 7.1010C3\nf 1 2 3\n", "'7.1010C3' is not a number"},
        Hostile{"two.obj", "v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n", ":2: vertex 1 has 2 numbers"},
        Hostile{"index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", ":4: face corner 4 names no vertex"},
        Hostile{"zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "names no vertex"},
        Hostile{"relative.obj", "v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 0 1 0\n", "names no vertex"},
        Hostile{"slashes.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/a 2 3\n", "'1/a'"},
        Hostile{"far.obj", "v 0 0 0\nv 1 0 0\nv 0 1e30 0\nf 1 2 3\n", "vertex 2 has coordinate"},
        Hostile{"overflow.obj", "v 0 0 0\nv 1 0 0\nv 0 1e999 0\nf 1 2 3\n", "vertex 2 has a NaN or infinite"},
        Hostile{"points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no 'f' faces"},
        // found by scripts/mutate: a mistyped keyword silently dropped its vertex or face
        Hostile{"keyword.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n9 0 0 1\nf 1 2 3\n", ":4: '9' is not an OBJ statement"},
        Hostile{"junk.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n[scene]\nf 1 2 3\n", ":4: '[scene]' is not an OBJ statement"},
        Hostile{"more.ply", kMore.c_str(), ":13: vertex 3 has 4 values, the header declares 3"},
        Hostile{"huge.ply", kHuge.c_str(), "more than the 0 bytes after the header can hold"},
        Hostile{"nan.ply", kPlyNan.c_str(), "vertex 1 has a NaN or infinite coordinate"},
        Hostile{"far.ply", kPlyFar.c_str(), "vertex 2 has coordinate"},
        Hostile{"index.ply", kPlyIndex.c_str(), "face 0 refers to vertex 454761243, outside 0..2"},
        Hostile{"trailing.ply", kPlyTrailing.c_str(), "data after the last element"},
        Hostile{"count.ply", kPlyCount.c_str(), "the count of list 'vertex_indices' is missing or invalid"},
        Hostile{"noheader.ply", "ply\nformat ascii 1.0\nelement vertex 3\n", "ends inside the header"},
        Hostile{"version.ply", "ply\nformat ascii 2.0\nend_header\n", "unsupported PLY version"},
        Hostile{"notply.ply", "solid x\n", "not a PLY file"}),
    [](const ::testing::TestParamInfo<Hostile>& info) {
      std::string n = info.param.name;
      for (char& c : n) if (c == '.') c = '_';
      return n;
    });

TEST(ObjReader, RefusesBinaryData) {
  const char bytes[] = "v 0 0 0\nv 1 0 0\0\nv 0 1 0\nf 1 2 3\n";
  const std::string text(bytes, sizeof bytes - 1);
  const Status s = load_status(write_bytes("binary.obj", text));
  ASSERT_FALSE(s.ok);
  EXPECT_NE(s.message.find("byte 15 is NUL"), std::string::npos) << s.message;
}

TEST(PlyReader, AcceptsTheMinimalFile) {
  const TriMesh m = load(write_bytes("ok.ply", kPlyOk));
  EXPECT_EQ(m.n_vertices(), 3);
  EXPECT_EQ(m.n_triangles(), 1);
}

// the nine files that crashed or hung assimp's PLY reader
std::vector<std::string> crash_meshes() {
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(std::string(PHYSFACE_TEST_DATA) + "/crash-meshes"))
    if (e.path().extension() == ".ply") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

TEST(CrashMeshes, EachGivesOneClearErrorQuickly) {
  const auto files = crash_meshes();
  ASSERT_GE(files.size(), 9u);
  for (const std::string& f : files) {
    const auto start = std::chrono::steady_clock::now();
    const Status s = load_status(f);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_FALSE(s.ok) << f;
    EXPECT_EQ(s.message.rfind(f, 0), 0u) << s.message;
    EXPECT_LT(seconds, 5.0) << f;  // a hang guard, not a speed measurement
  }
}

TEST(CrashMeshes, TheCommandLineExitsTwoWithOneLine) {
  for (const std::string& f : crash_meshes()) {
    const auto r = test::run_shell("timeout 20 " + std::string(PHYSFACE_BINARY) + " info --set scene.mesh=" + f);
    EXPECT_EQ(r.code, 2) << f << "\n" << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_NE(r.output.find(f), std::string::npos) << r.output;
  }
}

// assimp's own failures on these files (abort, segfault, endless loop) are contained in its child
TEST(AssimpImport, ContainsTheImportersCrashesAndHangs) {
  const std::string dir = std::string(PHYSFACE_TEST_DATA) + "/crash-meshes/";
  RawMesh raw;
  const Status abort = import_with_assimp(dir + "crash_triangulate.ply", 10, &raw);
  ASSERT_FALSE(abort.ok);
  EXPECT_NE(abort.message.find("crashed"), std::string::npos) << abort.message;
  for (const std::string& f : crash_meshes()) EXPECT_FALSE(import_with_assimp(f, 2.0, &raw).ok) << f;
  const auto start = std::chrono::steady_clock::now();
  const Status hang = import_with_assimp(dir + "timeout-515f1ad5cdd0a3df703072b24b782737b24f3bc3.ply", 1.0, &raw);
  ASSERT_FALSE(hang.ok);
  EXPECT_NE(hang.message.find("did not finish within 1 s"), std::string::npos) << hang.message;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 5.0);
}

TEST(AssimpImport, ReadsAnStlAsTheWeldedFace) {
  const TriMesh face = load(kFace);
  const std::string stl = tmp_path("face.stl");
  ASSERT_TRUE(write_mesh(stl, face.vertices, face.triangles).ok);
  const TriMesh back = load(stl);
  ASSERT_EQ(back.n_vertices(), face.n_vertices());  // the soup welded back, in first-appearance order
  EXPECT_EQ(back.n_triangles(), face.n_triangles());
  const Status garbage = load_status(write_bytes("garbage.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0\n"));
  EXPECT_FALSE(garbage.ok);
}

}  // namespace
}  // namespace physface
