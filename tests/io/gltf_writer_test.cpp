// The glTF binary writer: the container layout, accessor bounds, targets and animations as the
// spec asks, a read-back through assimp's importer, and the documents it refuses.
#include <gtest/gtest.h>

#include <assimp/Importer.hpp>
#include <assimp/scene.h>

#include <filesystem>

#include "physface/io/gltf_io.h"
#include "support/files.h"
#include "support/glb.h"

namespace physface {
namespace {

// a tetrahedron with one morph target, a child node and a two-key animation
GltfDocument tetrahedron() {
  GltfDocument d;
  GltfMesh m;
  m.name = "tet";
  m.positions.resize(3, 4);
  m.positions << 0, 1, 0, 0,  //
      0, 0, 1, 0,             //
      0, 0, 0, 1;
  m.normals = (m.positions.colwise() - Vec3(0.25, 0.25, 0.25)).colwise().normalized();
  m.colours = Matrix3X::Constant(3, 4, 0.5);
  m.triangles.resize(3, 4);
  m.triangles << 0, 0, 0, 1,  //
      2, 1, 3, 2,             //
      1, 3, 2, 3;
  GltfMorphTarget t;
  t.name = "lift";
  t.position_delta = Matrix3X::Zero(3, 4);
  t.position_delta(1, 3) = 0.5;
  t.position_delta(0, 1) = -0.25;
  t.normal_delta = Matrix3X::Zero(3, 4);
  m.targets.push_back(t);
  m.extras_json = R"({"targetJawDegrees": [3]})";
  d.meshes.push_back(m);
  d.nodes.push_back({"root", -1, Vec3::Zero(), {1}, ""});
  d.nodes.push_back({"tet", 0, Vec3(1, 2, 3), {}, R"({"axis": [1, 0, 0]})"});
  d.roots = {0};
  GltfAnimation a;
  a.name = "lift";
  a.times = {0.0, 0.5};
  a.weights.push_back({1, {0.0, 1.0}});
  a.rotations.push_back({1, {Eigen::Quaterniond::Identity(), Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Vec3::UnitX()))}});
  d.animations.push_back(a);
  d.extras_json = R"({"physface": {"version": "test"}})";
  return d;
}

TEST(GltfWriter, ContainerBoundsTargetsAndAnimationFollowTheSpec) {
  std::string bytes;
  ASSERT_TRUE(encode_glb(tetrahedron(), &bytes).ok);
  const test::Glb g = test::Glb::parse(bytes);
  EXPECT_EQ(g.magic, 0x46546C67u);
  EXPECT_EQ(g.version, 2u);
  EXPECT_EQ(g.length, bytes.size());
  EXPECT_EQ(g.json_type, 0x4E4F534Au);
  EXPECT_EQ(g.bin_type, 0x004E4942u);
  EXPECT_EQ(g.json_length % 4, 0u);
  EXPECT_EQ(g.bin_length % 4, 0u);
  EXPECT_EQ(20 + g.json_length + 8 + g.bin_length, bytes.size());
  const auto& j = g.json;
  EXPECT_EQ(j["asset"]["version"], "2.0");
  EXPECT_EQ(j["asset"]["extras"]["physface"]["version"], "test");
  // every view 4-byte aligned and inside the buffer
  for (const auto& v : j["bufferViews"]) {
    EXPECT_EQ(v["byteOffset"].get<std::size_t>() % 4, 0u);
    EXPECT_LE(v["byteOffset"].get<std::size_t>() + v["byteLength"].get<std::size_t>(), g.bin_length);
  }
  const auto& prim = j["meshes"][0]["primitives"][0];
  // POSITION min/max are those of the stored floats, for the base and the target
  for (int accessor : {prim["attributes"]["POSITION"].get<int>(), prim["targets"][0]["POSITION"].get<int>()}) {
    const std::vector<double> x = g.accessor(accessor);
    for (int c = 0; c < 3; ++c) {
      double lo = 1e9, hi = -1e9;
      for (std::size_t k = static_cast<std::size_t>(c); k < x.size(); k += 3) lo = std::min(lo, x[k]), hi = std::max(hi, x[k]);
      EXPECT_EQ(j["accessors"][accessor]["min"][c].get<double>(), lo);
      EXPECT_EQ(j["accessors"][accessor]["max"][c].get<double>(), hi);
    }
  }
  const std::vector<double> delta = g.accessor(prim["targets"][0]["POSITION"]);
  EXPECT_EQ(delta[3 * 3 + 1], 0.5);
  EXPECT_EQ(delta[1 * 3 + 0], -0.25);
  EXPECT_EQ(j["meshes"][0]["extras"]["targetNames"][0], "lift");
  EXPECT_EQ(j["meshes"][0]["extras"]["targetJawDegrees"][0], 3);
  EXPECT_EQ(j["meshes"][0]["weights"].size(), 1u);
  EXPECT_EQ(j["nodes"][1]["translation"][2], 3.0);
  EXPECT_EQ(j["nodes"][1]["extras"]["axis"][0], 1);
  // the animation: one shared input with min/max, a weights and a rotation channel
  const auto& anim = j["animations"][0];
  ASSERT_EQ(anim["channels"].size(), 2u);
  EXPECT_EQ(anim["channels"][0]["target"]["path"], "weights");
  EXPECT_EQ(anim["channels"][1]["target"]["path"], "rotation");
  const int input = anim["samplers"][0]["input"];
  EXPECT_EQ(j["accessors"][input]["max"][0].get<double>(), 0.5);
  const std::vector<double> q = g.accessor(anim["samplers"][1]["output"]);
  ASSERT_EQ(q.size(), 8u);
  EXPECT_NEAR(q[4], std::sin(0.15), 1e-7);  // x of the second key, then y z w
  EXPECT_NEAR(q[7], std::cos(0.15), 1e-7);
}

TEST(GltfWriter, AssimpReadsTheMeshAndItsNamedTargetBack) {
  const std::string dir = test::fresh_dir("physface_gltf", "assimp");
  const std::string path = dir + "/tet.glb";
  ASSERT_TRUE(write_glb(path, tetrahedron()).ok);
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(path, 0);
  ASSERT_NE(scene, nullptr) << importer.GetErrorString();
  ASSERT_EQ(scene->mNumMeshes, 1u);
  const aiMesh* mesh = scene->mMeshes[0];
  ASSERT_EQ(mesh->mNumVertices, 4u);
  ASSERT_EQ(mesh->mNumAnimMeshes, 1u);
  EXPECT_STREQ(mesh->mAnimMeshes[0]->mName.C_Str(), "lift");
  const aiVector3D lifted = mesh->mAnimMeshes[0]->mVertices[3];  // assimp stores the target's absolute positions
  EXPECT_NEAR(lifted.y, 0.5, 1e-6);
  EXPECT_NEAR(lifted.z, 1.0, 1e-6);
  EXPECT_NEAR(mesh->mAnimMeshes[0]->mVertices[1].x, 0.75, 1e-6);
}

TEST(GltfWriter, RefusesDocumentsTheFormatCannotHoldAndWritesNothing) {
  auto refused = [](GltfDocument d, const std::string& why) {
    std::string bytes;
    const Status s = encode_glb(d, &bytes);
    EXPECT_FALSE(s.ok) << why;
    EXPECT_NE(s.message.find(why), std::string::npos) << s.message;
  };
  GltfDocument d = tetrahedron();
  d.meshes[0].normals(0, 0) = 2;
  refused(d, "not unit length");
  d = tetrahedron();
  d.meshes[0].triangles(0, 0) = 4;
  refused(d, "out of range");
  d = tetrahedron();
  d.meshes[0].targets[0].position_delta(0, 0) = std::nan("");
  refused(d, "not finite");
  d = tetrahedron();
  d.meshes[0].targets[0].position_delta.resize(3, 3);
  refused(d, "wrong vertex count");
  d = tetrahedron();
  d.roots = {0, 1};
  refused(d, "in the tree 2 times");
  d = tetrahedron();
  d.nodes[1].children = {0};
  d.roots = {1};
  refused(d, "in the tree 2 times");
  d = tetrahedron();
  d.nodes[1].children = {0};
  d.roots = {};
  refused(d, "cycle");
  d = tetrahedron();
  d.animations[0].times = {0.0, 0.0};
  refused(d, "increase strictly");
  d = tetrahedron();
  d.animations[0].times = {1.0, 1.0 + 1e-12};  // distinct as doubles, one float32
  refused(d, "increase strictly");
  d = tetrahedron();
  d.animations[0].weights[0].values = {0.0};
  refused(d, "one weight per morph target and key time");
  d = tetrahedron();
  d.animations[0].rotations[0].values[1].coeffs() *= 2;
  refused(d, "unit quaternion");
  d = tetrahedron();
  d.nodes[1].extras_json = "[1]";
  refused(d, "extras must be a JSON object");

  const std::string dir = test::fresh_dir("physface_gltf", "refused");
  d = tetrahedron();
  d.meshes[0].normals(0, 0) = 2;
  EXPECT_FALSE(write_glb(dir + "/x.glb", d).ok);
  EXPECT_FALSE(write_glb(dir + "/missing/x.glb", tetrahedron()).ok);
  EXPECT_TRUE(std::filesystem::is_empty(dir));
}

}  // namespace
}  // namespace physface
