// export-rig and animate -o clip.glb (issue 24): the rig's targets are the settled equilibria
// minus the relaxed face, Khronos' validator passes them, assimp reads them back, the provenance
// and the linear-blend error are recorded, bad requests write nothing, and three.js draws the rig.
#include <gtest/gtest.h>

#include <assimp/Importer.hpp>
#include <assimp/scene.h>

#include <filesystem>

#include "physface/io/image_io.h"
#include "support/cli.h"
#include "support/default_face.h"
#include "support/files.h"
#include "support/glb.h"

namespace physface {
namespace {

namespace fs = std::filesystem;

const std::string kTools = std::string(PHYSFACE_SOURCE_DIR) + "/tools/npm";

// Khronos' validator under node: "0 errors, 0 warnings" and exit 0
void expect_valid(const std::string& path) {
  const test::CliRun v = test::run_shell("node " + kTools + "/validate-gltf.mjs " + path);
  EXPECT_EQ(v.code, 0) << v.output;
  EXPECT_NE(v.output.find(": 0 errors, 0 warnings, 0 infos, 0 hints"), std::string::npos) << v.output;
}

const aiMesh* mesh_named(const aiScene* scene, const std::string& name) {
  for (unsigned k = 0; k < scene->mNumMeshes; ++k)
    if (name == scene->mMeshes[k]->mName.C_Str()) return scene->mMeshes[k];
  return nullptr;
}

TEST(ExportRig, TargetsAreTheSettledShapesAndPassTheValidator) {
  const std::string dir = test::fresh_dir("physface_rig", "bake");
  const std::string rig = dir + "/face.glb";
  const test::CliRun r = test::run_physface("export-rig -o " + rig + " --aus 12,26 --expressions happiness");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("3 morph targets (2 AUs at intensity 1, 1 expressions)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("happiness"), std::string::npos) << r.output;
  expect_valid(rig);

  // the targets, read back by assimp, are the simulated displacements (float32: within 1e-5 cm)
  const World& w = test::default_face();
  const Matrix3X relaxed = test::settled_surface(w, {});
  ControlRequest au12, au26, happy;
  au12.aus.push_back({12, 1.0});
  au26.aus.push_back({26, 1.0});
  happy.expressions.push_back({"happiness", 1.0});
  const std::vector<std::pair<std::string, Matrix3X>> expected = {
      {"AU12_lip_corner_puller", test::settled_surface(w, au12)},
      {"AU26_jaw_drop", test::settled_surface(w, au26)},
      {"expression_happiness", test::settled_surface(w, happy)}};
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(rig, 0);
  ASSERT_NE(scene, nullptr) << importer.GetErrorString();
  const aiMesh* face = mesh_named(scene, "face");
  ASSERT_NE(face, nullptr);
  ASSERT_EQ(face->mNumVertices, static_cast<unsigned>(w.model.n_surface));
  ASSERT_EQ(face->mNumAnimMeshes, expected.size());
  double worst_base = 0, worst_target = 0, largest_motion = 0;
  for (unsigned v = 0; v < face->mNumVertices; ++v) {
    const aiVector3D& p = face->mVertices[v];
    worst_base = std::max(worst_base, (Vec3(p.x, p.y, p.z) - relaxed.col(v)).norm());
  }
  for (std::size_t k = 0; k < expected.size(); ++k) {
    const aiAnimMesh* t = face->mAnimMeshes[k];
    EXPECT_EQ(t->mName.C_Str(), expected[k].first);
    ASSERT_EQ(t->mNumVertices, face->mNumVertices);
    for (unsigned v = 0; v < t->mNumVertices; ++v) {
      const aiVector3D& p = t->mVertices[v];  // absolute: base + delta
      worst_target = std::max(worst_target, (Vec3(p.x, p.y, p.z) - expected[k].second.col(v)).norm());
      largest_motion = std::max(largest_motion, (expected[k].second.col(v) - relaxed.col(v)).norm());
    }
  }
  EXPECT_LT(worst_base, 1e-5);
  EXPECT_LT(worst_target, 1e-5);
  EXPECT_GT(largest_motion, 0.5);  // the jaw drop moves the chin centimetres: the check is not vacuous
  for (const char* part : {"eyes", "upper_teeth", "lower_teeth", "mouth_cavity"})
    EXPECT_NE(mesh_named(scene, part), nullptr) << part;

  // the tree: the lower teeth hang on the jaw joint at the model's hinge; the provenance
  const test::Glb g = test::Glb::read(rig);
  const auto& nodes = g.json["nodes"];
  int jaw = -1;
  for (std::size_t k = 0; k < nodes.size(); ++k)
    if (nodes[k]["name"] == "jaw") jaw = static_cast<int>(k);
  ASSERT_GE(jaw, 0);
  ASSERT_EQ(nodes[jaw]["children"].size(), 1u);
  EXPECT_EQ(nodes[nodes[jaw]["children"][0].get<int>()]["name"], "lower_teeth");
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(nodes[jaw]["translation"][c].get<double>(), w.model.jaw_pivot[c], 1e-12);
    EXPECT_NEAR(nodes[jaw]["extras"]["axis"][c].get<double>(), w.model.jaw_axis[c], 1e-12);
  }
  const auto& face_extras = g.json["meshes"][0]["extras"];
  EXPECT_EQ(face_extras["targetJawDegrees"][0].get<double>(), 0.0);
  EXPECT_EQ(face_extras["targetJawDegrees"][1].get<double>(), w.facs.find_au(26)->jaw_deg);
  const auto& p = g.json["asset"]["extras"]["physface"];
  EXPECT_FALSE(p["version"].get<std::string>().empty());
  const test::CliRun sum = test::run_shell("sha256sum " + w.scene.source);
  EXPECT_EQ(p["scene"]["file"]["sha256"].get<std::string>(), sum.output.substr(0, 64));
  EXPECT_EQ(p["muscles"]["sha256"].get<std::string>().size(), 64u);
  // happiness is 6+12+25: with 12 and 26 baked, the blend misses 6 and 25 and says so
  const auto& blend = p["linear_blend_error"][0];
  EXPECT_EQ(blend["expression"], "happiness");
  EXPECT_EQ(blend["aus_not_baked"], nlohmann::json({6, 25}));
  EXPECT_GT(blend["rms_cm"].get<double>(), 0);
}

TEST(ExportRig, TheFullRigsLinearBlendStaysNearEachSimulatedExpression) {
  // all 23 AUs and six expressions: the blend of each expression's AUs against its simulation
  const std::string dir = test::fresh_dir("physface_rig", "full");
  const test::CliRun r = test::run_physface("export-rig -o " + dir + "/face.glb");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto blends = test::Glb::read(dir + "/face.glb").json["asset"]["extras"]["physface"]["linear_blend_error"];
  ASSERT_EQ(blends.size(), 6u);
  for (const auto& b : blends) {
    EXPECT_FALSE(b.contains("aus_not_baked")) << b.dump();
    // measured 6-24% of the expression's RMS motion (fear the most: 7 AUs whose muscles saturate
    // and share the mouth corners); the blend is an approximation, not the physics
    EXPECT_LT(b["relative_rms"].get<double>(), 0.35) << b.dump();
    EXPECT_GT(b["relative_rms"].get<double>(), 0.01) << b.dump();
  }
}

TEST(ExportRig, BadRequestsGetOneLineExitTwoAndNoFile) {
  const std::string dir = test::fresh_dir("physface_rig", "bad");
  const std::string out = dir + "/face.glb";
  struct Case {
    std::string args, says;
  };
  const Case cases[] = {
      {"-o " + dir + "/face.gltf", "name the output .glb"},
      {"-o " + dir + "/missing/face.glb", "does not exist"},
      {"-o " + out + " --aus 28", "AU 28 cannot be baked"},
      {"-o " + out + " --aus 99", "not in the FACS table"},
      {"-o " + out + " --aus 12,12", "listed twice"},
      {"-o " + out + " --aus 12:0.5", "not an action unit number"},
      {"-o " + out + " --intensity 0", "--intensity must lie in (0, 2]"},
      {"-o " + out + " --intensity 2.5", "--intensity must lie in (0, 2]"},
      {"-o " + out + " --expressions joy", "unknown expression 'joy'"},
      {"-o " + out + " --aus none --expressions none", "nothing to bake"},
  };
  for (const auto& c : cases) {
    const test::CliRun r = test::run_physface("export-rig " + c.args);
    EXPECT_EQ(r.code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.says), std::string::npos) << c.args << "\n" << r.output;
  }
  EXPECT_TRUE(fs::is_empty(dir));
}

TEST(AnimateRig, WeightTracksFollowTheScriptAndMeasureTheirApproximation) {
  const std::string dir = test::fresh_dir("physface_rig", "animate");
  const std::string clip = dir + "/clip.glb";
  const std::string script = std::string(PHYSFACE_SOURCE_DIR) + "/assets/scripts/smile_then_surprise.toml";
  const test::CliRun r = test::run_physface("animate --script " + script + " -o " + clip + " --dynamics quasi-static --fps 5");
  ASSERT_EQ(r.code, 0) << r.output;
  expect_valid(clip);
  // "fall from the simulated frames by RMS 0.03 cm, max 0.36 cm": quasi-static frames at 5/s
  const auto at = r.output.find("by RMS ");
  ASSERT_NE(at, std::string::npos) << r.output;
  const double rms = std::stod(r.output.substr(at + 7));
  EXPECT_GT(rms, 0);
  EXPECT_LT(rms, 0.08) << r.output;

  const test::Glb g = test::Glb::read(clip);
  const auto& anim = g.json["animations"][0];
  ASSERT_EQ(anim["channels"].size(), 2u);  // the face's weights and the jaw's rotation
  const std::vector<double> times = g.accessor(anim["samplers"][0]["input"]);
  ASSERT_EQ(times.size(), 16u);  // 3 s at 5 frames/s, both ends
  EXPECT_NEAR(times.back(), 3.0, 1e-6);
  const auto names = g.json["meshes"][0]["extras"]["targetNames"];
  const std::vector<double> weights = g.accessor(anim["samplers"][0]["output"]);
  ASSERT_EQ(weights.size(), times.size() * names.size());
  // the script's weights at its times (TimelineEvent::weight): every event at 0 at t = 0, and the
  // last frame is the surprise apex with the smile released
  for (std::size_t k = 0; k < names.size(); ++k) EXPECT_EQ(weights[k], 0.0) << names[k];
  double last_max = 0;
  for (std::size_t k = 0; k < names.size(); ++k) last_max = std::max(last_max, weights[(times.size() - 1) * names.size() + k]);
  EXPECT_NEAR(last_max, 1.0, 1e-6);
}

TEST(RigPreview, ThreeJsInHeadlessChromiumDrawsTheSmile) {
  if (test::run_shell("command -v chromium").code != 0) GTEST_SKIP() << "chromium is not installed";
  const std::string dir = test::fresh_dir("physface_rig", "preview");
  ASSERT_EQ(test::run_physface("export-rig -o " + dir + "/rig.glb --aus 12 --expressions none").code, 0);
  const std::string preview = std::string(PHYSFACE_SOURCE_DIR) + "/scripts/rig-preview " + dir + "/rig.glb ";
  const test::CliRun relaxed = test::run_shell(preview + dir + "/relaxed.png --size 256x256");
  ASSERT_EQ(relaxed.code, 0) << relaxed.output;
  const test::CliRun smile = test::run_shell(preview + dir + "/smile.png AU12_lip_corner_puller 1 --size 256x256");
  ASSERT_EQ(smile.code, 0) << smile.output;
  const test::CliRun wrong = test::run_shell(preview + dir + "/wrong.png AU99_nothing");
  EXPECT_EQ(wrong.code, 1);
  EXPECT_NE(wrong.output.find("no morph target AU99_nothing"), std::string::npos) << wrong.output;
  EXPECT_FALSE(fs::exists(dir + "/wrong.png"));

  Image a, b;
  ASSERT_TRUE(read_png(dir + "/relaxed.png", &a).ok);
  ASSERT_TRUE(read_png(dir + "/smile.png", &b).ok);
  ASSERT_EQ(a.width, 256);
  // the face fills a sensible share of the frame in skin tones (red above blue)
  int skin = 0, changed_upper = 0, changed_lower = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) {
      const std::uint8_t *p = a.pixel(x, y), *q = b.pixel(x, y);
      skin += p[0] > 90 && p[0] > p[2] + 25;
      const int d = std::abs(p[0] - q[0]) + std::abs(p[1] - q[1]) + std::abs(p[2] - q[2]);
      if (d > 30) (y < a.height / 2 ? changed_upper : changed_lower)++;
    }
  const double n = a.width * a.height;
  EXPECT_GT(skin / n, 0.25);
  EXPECT_LT(skin / n, 0.75);
  // the smile changes the mouth, not the brows
  EXPECT_GT(changed_lower, 150);
  EXPECT_LT(changed_upper, changed_lower / 5);
}

}  // namespace
}  // namespace physface
