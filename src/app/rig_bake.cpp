#include "app/rig_bake.h"

#include <cctype>
#include <cmath>
#include <cstdio>

#include "app/face_view.h"
#include "physface/io/file_hash.h"
#include "physface/render/face_decor.h"
#include "physface/render/renderer.h"

#ifndef PHYSFACE_VERSION
#define PHYSFACE_VERSION "unknown"
#endif

namespace physface {

namespace {

std::string snake_case(const std::string& text) {
  std::string out;
  for (char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (std::isalnum(u)) out.push_back(static_cast<char>(std::tolower(u)));
    else if (!out.empty() && out.back() != '_') out.push_back('_');
  }
  while (!out.empty() && out.back() == '_') out.pop_back();
  return out;
}

// "_x0.5" unless the value is 1
std::string scale_suffix(Real value) {
  if (value == 1) return "";
  char text[32];
  std::snprintf(text, sizeof text, "_x%g", value);
  return text;
}

// the renderer's colours are display values; glTF vertex colours and factors are linear
Vec3 linear_from_display(const Vec3& c) {
  return c.unaryExpr([](Real v) {
    v = std::clamp<Real>(v, 0, 1);
    return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
  });
}

Matrix3X linear_from_display(const Matrix3X& c) {
  Matrix3X out(3, c.cols());
  for (Index v = 0; v < c.cols(); ++v) out.col(v) = linear_from_display(Vec3(c.col(v)));
  return out;
}

nlohmann::json file_record(const std::string& path) {
  nlohmann::json j = {{"path", path}};
  std::string hex;
  if (!path.empty() && sha256_file(path, &hex)) j["sha256"] = hex;
  return j;
}

nlohmann::json vec(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

}  // namespace

std::string au_shape_name(const ActionUnit& au, Real intensity) {
  return "AU" + std::to_string(au.id) + "_" + snake_case(au.name) + scale_suffix(intensity);
}

std::string expression_shape_name(const std::string& expression, Real emphasis) {
  return "expression_" + snake_case(expression) + scale_suffix(emphasis);
}

std::string request_shape_name(const World& world, const ControlRequest& r) {
  std::string name;
  auto add = [&name](const std::string& part) {
    if (!name.empty()) name += '+';
    name += part;
  };
  for (const auto& e : r.expressions) add(expression_shape_name(e.name, e.emphasis));
  for (const auto& a : r.aus) {
    const ActionUnit* au = world.facs.find_au(a.id);
    std::string unknown = "AU";
    unknown += std::to_string(a.id);
    add(au ? au_shape_name(*au, a.intensity) : unknown);
  }
  for (const auto& m : r.muscles) {
    std::string part = "muscle_";
    part += m.name;
    part += scale_suffix(m.value);
    add(part);
  }
  if (r.jaw_deg) {
    char text[48];
    std::snprintf(text, sizeof text, "jaw_%gdeg", *r.jaw_deg);
    add(text);
  }
  return name.empty() ? "relaxed" : name;
}

bool bake_shape(const World& world, const ControlRequest& request, const std::string& name, BakedShape* out,
                std::string* failure) {
  SettleResult r;
  if (Status s = settle(world, request, &r); !s) throw UsageError{s.message};
  if (!r.summary.usable()) {
    *failure = name + ": " + r.summary.message;
    return false;
  }
  if (Index bad = first_inverted_element(world.model, r.state); bad >= 0) {
    *failure = name + ": " + describe_element(world.model, bad) + " is inverted at equilibrium";
    return false;
  }
  out->name = name;
  out->request = request;
  out->jaw_deg = r.controls.jaw_deg;
  out->positions = surface_positions(world.model, r.state);
  out->work = settle_work(r);
  return true;
}

Matrix3X blend(const Matrix3X& relaxed, const std::vector<BakedShape>& shapes, const std::vector<Real>& weights) {
  Matrix3X x = relaxed;
  for (std::size_t k = 0; k < shapes.size() && k < weights.size(); ++k)
    if (weights[k] != 0) x += weights[k] * (shapes[k].positions - relaxed);
  return x;
}

ShapeError shape_error(const Matrix3X& a, const Matrix3X& b) {
  ShapeError e;
  if (a.cols() == 0) return e;
  const Eigen::RowVectorXd d = (a - b).colwise().norm();
  e.rms = std::sqrt(d.squaredNorm() / static_cast<Real>(d.size()));
  e.max = d.maxCoeff();
  return e;
}

nlohmann::json rig_provenance(const World& world) {
  const SceneSpec& s = world.scene;
  return {{"version", PHYSFACE_VERSION},
          {"units", "cm"},
          {"scene", {{"name", s.name}, {"file", file_record(s.source)}}},
          {"mesh", file_record(s.mesh_path)},
          {"muscles", file_record(s.muscles_path)},
          {"facs", file_record(s.facs_path)},
          {"refine", s.refine},
          {"solver", equilibrium_solver_name(s.equilibrium.solver)}};
}

GltfDocument rig_document(const World& world, const Matrix3X& relaxed, const std::vector<BakedShape>& shapes,
                          const nlohmann::json& asset_extras, int* jaw_node) {
  const FaceModel& m = world.model;
  GltfDocument doc;
  doc.generator = std::string("physface ") + PHYSFACE_VERSION;
  doc.extras_json = asset_extras.dump();

  FaceDecor decor;
  const bool has_decor = default_face_decor(world, &decor);
  const RenderOptions look = default_render_options();

  GltfMesh face;
  face.name = "face";
  face.positions = relaxed;
  face.normals = vertex_normals(m.surface, relaxed);
  face.triangles = m.surface.triangles;
  face.material = {"skin", Vec3::Ones(), 0.55, 0};
  face.colours = linear_from_display(
      has_decor ? skin_marking_colours(m.surface, mediapipe_skin_marking_ids(), look.skin.diffuse)
                : Matrix3X(look.skin.diffuse.replicate(1, m.n_surface)));
  nlohmann::json jaw_degrees = nlohmann::json::array();
  for (const auto& s : shapes) {
    GltfMorphTarget t;
    t.name = s.name;
    t.position_delta = s.positions - relaxed;
    t.normal_delta = vertex_normals(m.surface, s.positions) - face.normals;
    face.targets.push_back(std::move(t));
    jaw_degrees.push_back(s.jaw_deg);
  }
  if (!shapes.empty())
    face.extras_json = nlohmann::json{{"targetJawDegrees", jaw_degrees},
                                      {"note", "rotate the jaw node by weight x targetJawDegrees about its axis"}}
                           .dump();
  doc.meshes.push_back(std::move(face));

  GltfNode head{"physface_head", -1, Vec3::Zero(), {}, ""};
  doc.nodes.push_back(head);
  doc.nodes.push_back({"face", 0, Vec3::Zero(), {}, ""});
  doc.nodes[0].children.push_back(kFaceNode);
  *jaw_node = -1;
  if (has_decor) {
    std::vector<DecorPart> parts = decor_parts(decor);
    const Vec3 pivot = m.has_jaw ? m.jaw_pivot : decor.jaw_pivot;
    const Vec3 axis = m.has_jaw ? m.jaw_axis : decor.jaw_axis;
    int lower = -1;
    for (auto& p : parts) {
      GltfMesh mesh;
      mesh.name = p.name;
      mesh.positions = p.on_jaw ? Matrix3X(p.positions.colwise() - pivot) : p.positions;
      mesh.normals = p.normals;
      mesh.colours = linear_from_display(p.colours);
      mesh.triangles = p.triangles;
      const bool wet = p.name == "eyes";
      mesh.material = {p.name, Vec3::Ones(), wet ? 0.25 : 0.5, 0};
      doc.meshes.push_back(std::move(mesh));
      const int mesh_id = static_cast<int>(doc.meshes.size()) - 1;
      doc.nodes.push_back({p.name, mesh_id, Vec3::Zero(), {}, ""});
      const int node = static_cast<int>(doc.nodes.size()) - 1;
      if (p.on_jaw) lower = node;
      else doc.nodes[0].children.push_back(node);
    }
    if (m.has_jaw) {
      nlohmann::json extras = {{"joint", "mandible"},
                               {"axis", vec(axis)},
                               {"min_deg", world.rig.jaw.min_deg},
                               {"max_deg", world.rig.jaw.max_deg},
                               {"note", "a positive angle about axis opens the mouth"}};
      doc.nodes.push_back({"jaw", -1, pivot, {}, extras.dump()});
      *jaw_node = static_cast<int>(doc.nodes.size()) - 1;
      doc.nodes[0].children.push_back(*jaw_node);
      if (lower >= 0) doc.nodes[static_cast<std::size_t>(*jaw_node)].children.push_back(lower);
    } else if (lower >= 0) {
      doc.nodes[static_cast<std::size_t>(lower)].translation = pivot;  // no hinge: the teeth stay put
      doc.nodes[0].children.push_back(lower);
    }
  }
  doc.roots = {0};
  return doc;
}

}  // namespace physface
