// Mesh reading and writing through assimp: vertex order kept, bad meshes rejected clearly.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "physface/io/mesh_io.h"

namespace physface {
namespace {

namespace fs = std::filesystem;

std::string tmp_path(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "physface_mesh_io_test";
  fs::create_directories(dir);
  return (dir / name).string();
}

std::string write_text(const std::string& name, const std::string& text) {
  const std::string p = tmp_path(name);
  std::ofstream(p) << text;
  return p;
}

TEST(ReadMesh, KeepsTheObjVertexOrder) {
  TriMesh mesh;
  std::vector<std::string> warnings;
  const std::string path = std::string(PHYSFACE_ASSET_DIR) + "/faces/mediapipe_canonical_face_model.obj";
  ASSERT_TRUE(read_mesh(path, &mesh, warnings).ok);
  EXPECT_EQ(mesh.n_vertices(), 468);
  EXPECT_EQ(mesh.n_triangles(), 898);
  // the file's first vertex line is (0, -3.406404, 5.979507); vertex 4 is the nose tip
  EXPECT_NEAR(mesh.vertices(1, 0), -3.406404, 1e-5);
  EXPECT_NEAR(mesh.vertices(2, 4), 7.586580, 1e-5);
}

class RoundTrip : public ::testing::TestWithParam<std::string> {};

TEST_P(RoundTrip, WritesAndReadsBackTheSameVerticesInOrder) {
  TriMesh mesh;
  std::vector<std::string> warnings;
  ASSERT_TRUE(read_mesh(std::string(PHYSFACE_ASSET_DIR) + "/faces/mediapipe_canonical_face_model_open.obj", &mesh, warnings).ok);
  const std::string out = tmp_path("roundtrip" + GetParam());
  ASSERT_TRUE(write_mesh(out, mesh.vertices, mesh.triangles).ok);
  TriMesh back;
  ASSERT_TRUE(read_mesh(out, &back, warnings).ok);
  ASSERT_EQ(back.n_vertices(), mesh.n_vertices());
  EXPECT_LT((back.vertices - mesh.vertices).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_EQ(back.n_triangles(), mesh.n_triangles());
}

INSTANTIATE_TEST_SUITE_P(Formats, RoundTrip, ::testing::Values(".obj", ".ply"));

TEST(WriteMesh, ObjKeepsEveryDoubleExactly) {
  // the text of an equilibrium written as OBJ holds the same doubles (17 significant digits), so
  // another tool, or the Python API's check against the command line (1e-12), reads them exactly;
  // read_mesh itself rounds positions to float on purpose (as every importer stores them)
  TriMesh mesh;
  std::vector<std::string> warnings;
  ASSERT_TRUE(read_mesh(std::string(PHYSFACE_ASSET_DIR) + "/faces/mediapipe_canonical_face_model_open.obj", &mesh, warnings).ok);
  Matrix3X x = mesh.vertices * (std::acos(-1.0) / 3);
  x.row(0).array() += 1e-13;
  const std::string out = tmp_path("exact.obj");
  ASSERT_TRUE(write_mesh(out, x, mesh.triangles).ok);
  std::ifstream in(out);
  std::string line;
  Index v = 0;
  while (std::getline(in, line)) {
    if (line.rfind("v ", 0) != 0) continue;
    std::istringstream s(line.substr(2));
    Vec3 p;
    s >> p.x() >> p.y() >> p.z();
    ASSERT_LT(v, x.cols());
    EXPECT_EQ(p, Vec3(x.col(v))) << "vertex " << v << ": " << line;
    ++v;
  }
  EXPECT_EQ(v, x.cols());
}

TEST(ReadMesh, MissingFileNamesThePath) {
  TriMesh m;
  std::vector<std::string> w;
  const Status s = read_mesh("/nonexistent/face.obj", &m, w);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.message.find("/nonexistent/face.obj"), std::string::npos);
}

TEST(ReadMesh, RejectsNotAMeshAndNaNAndEmpty) {
  TriMesh m;
  std::vector<std::string> w;
  EXPECT_FALSE(read_mesh(write_text("garbage.obj", "this is not a mesh\n\x01\x02"), &m, w).ok);
  const Status nan = read_mesh(write_text("nan.obj", "v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n"), &m, w);
  EXPECT_FALSE(nan.ok);
  EXPECT_NE(nan.message.find("NaN"), std::string::npos) << nan.message;
  EXPECT_FALSE(read_mesh(write_text("empty.obj", "# nothing\n"), &m, w).ok);
}

TEST(CheckMesh, RepairsDegenerateDuplicateAndFlippedTriangles) {
  TriMesh m;
  m.vertices.resize(3, 4);
  m.vertices << 0, 1, 0, 1,  //
      0, 0, 1, 1,            //
      0, 0, 0, 0;
  m.triangles.resize(3, 4);
  m.triangles << 0, 1, 0, 0,  //
      1, 2, 1, 0,             //
      2, 3, 2, 1;             // triangle 1 is wound the other way; 2 duplicates 0; 3 is degenerate
  std::vector<std::string> w;
  ASSERT_TRUE(check_mesh("test", m, w).ok);
  EXPECT_EQ(m.n_triangles(), 2);
  EXPECT_EQ(w.size(), 2u);
  const auto edges = mesh_edges(m);
  for (const auto& e : edges)
    if (e.a == 1 && e.b == 2) {
      EXPECT_TRUE(e.left_tri >= 0 && e.right_tri >= 0);
    }
}

TEST(CheckMesh, RejectsNonManifoldEdges) {
  TriMesh m;
  m.vertices.resize(3, 5);
  m.vertices << 0, 1, 0, 0, 1, 0, 0, 1, -1, 1, 0, 0, 0, 1, 1;
  m.triangles.resize(3, 3);
  m.triangles << 0, 0, 0, 1, 1, 1, 2, 3, 4;
  std::vector<std::string> w;
  const Status s = check_mesh("nm", m, w);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.message.find("non-manifold"), std::string::npos);
}

TEST(WriteMesh, UnwritablePathFailsAndLeavesNothing) {
  const Status s = write_mesh("/nonexistent_dir/out.obj", Matrix3X::Zero(3, 3), Matrix3Xi::Zero(3, 0));
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.message.find("/nonexistent_dir"), std::string::npos);
  Matrix3X bad = Matrix3X::Zero(3, 3);
  bad(0, 0) = std::nan("");
  EXPECT_FALSE(write_mesh(tmp_path("nan_out.obj"), bad, Matrix3Xi::Zero(3, 0)).ok);
  EXPECT_FALSE(fs::exists(tmp_path("nan_out.obj")));
}

}  // namespace
}  // namespace physface
