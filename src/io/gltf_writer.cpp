// glTF 2.0 binary writer (spec: registry.khronos.org/glTF/specs/2.0). One buffer, one buffer view
// per accessor, every view 4-byte aligned; POSITION accessors (base and morph) carry the min/max
// of the float32 values actually stored, as the validator checks them against the data.
#include "physface/io/gltf_io.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>

#include "physface/io/temporary_file.h"

namespace physface {

namespace {

using json = nlohmann::json;

constexpr int kFloat = 5126, kUnsignedInt = 5125;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;

bool all_finite(const Matrix3X& m) { return m.allFinite(); }

Status parse_extras(const std::string& text, const std::string& where, json* out) {
  if (text.empty()) return Status::success();
  json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return Status::error(where + ": extras must be a JSON object");
  *out = std::move(j);
  return Status::success();
}

class Builder {
 public:
  // appends raw bytes as a new buffer view; returns its index
  int view(const void* data, std::size_t bytes, int target) {
    while (bin_.size() % 4) bin_.push_back('\0');
    json v = {{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", bytes}};
    if (target) v["target"] = target;
    const auto* p = static_cast<const char*>(data);
    bin_.insert(bin_.end(), p, p + bytes);
    views_.push_back(std::move(v));
    return static_cast<int>(views_.size()) - 1;
  }

  // a VEC3 float accessor of the columns of m; with_bounds adds min/max of the stored floats
  int vec3(const Matrix3X& m, bool with_bounds, int target = kArrayBuffer) {
    std::vector<float> f(static_cast<std::size_t>(3 * m.cols()));
    for (Index c = 0; c < m.cols(); ++c)
      for (int r = 0; r < 3; ++r) f[static_cast<std::size_t>(3 * c + r)] = static_cast<float>(m(r, c));
    json a = {{"bufferView", view(f.data(), f.size() * sizeof(float), target)},
              {"componentType", kFloat},
              {"count", m.cols()},
              {"type", "VEC3"}};
    if (with_bounds) bounds(f, 3, &a);
    return accessor(std::move(a));
  }

  int floats(const std::vector<float>& f, int components, const char* type, bool with_bounds) {
    json a = {{"bufferView", view(f.data(), f.size() * sizeof(float), 0)},
              {"componentType", kFloat},
              {"count", f.size() / static_cast<std::size_t>(components)},
              {"type", type}};
    if (with_bounds) bounds(f, components, &a);
    return accessor(std::move(a));
  }

  int indices(const Matrix3Xi& t) {
    std::vector<std::uint32_t> u(static_cast<std::size_t>(3 * t.cols()));
    std::uint32_t hi = 0, lo = UINT32_MAX;
    for (Index c = 0; c < t.cols(); ++c)
      for (int r = 0; r < 3; ++r) {
        const auto v = static_cast<std::uint32_t>(t(r, c));
        u[static_cast<std::size_t>(3 * c + r)] = v;
        hi = std::max(hi, v);
        lo = std::min(lo, v);
      }
    json a = {{"bufferView", view(u.data(), u.size() * sizeof(std::uint32_t), kElementArrayBuffer)},
              {"componentType", kUnsignedInt},
              {"count", u.size()},
              {"type", "SCALAR"}};
    return accessor(std::move(a));
  }

  json views() const { return views_; }
  json accessors() const { return accessors_; }
  const std::string& bin() const { return bin_; }

 private:
  static void bounds(const std::vector<float>& f, int components, json* a) {
    std::vector<float> lo(static_cast<std::size_t>(components), INFINITY), hi(static_cast<std::size_t>(components), -INFINITY);
    for (std::size_t i = 0; i < f.size(); ++i) {
      const std::size_t c = i % static_cast<std::size_t>(components);
      lo[c] = std::min(lo[c], f[i]);
      hi[c] = std::max(hi[c], f[i]);
    }
    (*a)["min"] = lo;
    (*a)["max"] = hi;
  }
  int accessor(json a) {
    accessors_.push_back(std::move(a));
    return static_cast<int>(accessors_.size()) - 1;
  }
  std::string bin_;
  json views_ = json::array(), accessors_ = json::array();
};

Status check_mesh(const GltfMesh& m, std::size_t index) {
  const std::string what = "glTF mesh " + std::to_string(index) + " ('" + m.name + "')";
  const Index n = m.positions.cols();
  if (n == 0 || m.triangles.cols() == 0) return Status::error(what + ": has no vertices or no triangles");
  if (m.normals.cols() != n) return Status::error(what + ": normals and positions differ in count");
  if (m.colours.cols() != 0 && m.colours.cols() != n) return Status::error(what + ": colours and positions differ in count");
  if (!all_finite(m.positions) || !all_finite(m.normals) || !all_finite(m.colours))
    return Status::error(what + ": a position, normal or colour is not finite");
  for (Index v = 0; v < n; ++v)
    if (std::abs(m.normals.col(v).norm() - 1) > 1e-4) return Status::error(what + ": normal " + std::to_string(v) + " is not unit length");
  if (m.triangles.minCoeff() < 0 || m.triangles.maxCoeff() >= n) return Status::error(what + ": a triangle's vertex id is out of range");
  const bool with_normals = !m.targets.empty() && m.targets.front().normal_delta.cols() != 0;
  for (const auto& t : m.targets) {
    if (t.name.empty()) return Status::error(what + ": a morph target has no name");
    if (t.position_delta.cols() != n) return Status::error(what + ": morph target '" + t.name + "' has the wrong vertex count");
    if ((t.normal_delta.cols() != 0) != with_normals || (with_normals && t.normal_delta.cols() != n))
      return Status::error(what + ": morph target '" + t.name + "' has normals where others have none, or the wrong count");
    if (!all_finite(t.position_delta) || !all_finite(t.normal_delta))
      return Status::error(what + ": morph target '" + t.name + "' has a value that is not finite");
  }
  return Status::success();
}

Status check_tree(const GltfDocument& d) {
  const int n = static_cast<int>(d.nodes.size());
  std::vector<int> parents(d.nodes.size(), 0);
  for (const auto& node : d.nodes) {
    if (node.mesh < -1 || node.mesh >= static_cast<int>(d.meshes.size()))
      return Status::error("glTF node '" + node.name + "': mesh index out of range");
    if (!node.translation.allFinite()) return Status::error("glTF node '" + node.name + "': translation is not finite");
    for (int c : node.children) {
      if (c < 0 || c >= n) return Status::error("glTF node '" + node.name + "': child index out of range");
      ++parents[static_cast<std::size_t>(c)];
    }
  }
  for (int r : d.roots) {
    if (r < 0 || r >= n) return Status::error("glTF scene: root node index out of range");
    ++parents[static_cast<std::size_t>(r)];
  }
  for (int k = 0; k < n; ++k)
    if (parents[static_cast<std::size_t>(k)] != 1)
      return Status::error("glTF node '" + d.nodes[static_cast<std::size_t>(k)].name + "' is in the tree " +
                           std::to_string(parents[static_cast<std::size_t>(k)]) + " times (must be once)");
  // the parent counts are all 1 and the roots are among them: a cycle would leave a node unreachable
  std::vector<int> stack(d.roots.begin(), d.roots.end());
  int seen = 0;
  while (!stack.empty()) {
    const int k = stack.back();
    stack.pop_back();
    ++seen;
    for (int c : d.nodes[static_cast<std::size_t>(k)].children) stack.push_back(c);
  }
  if (seen != n) return Status::error("glTF nodes form a cycle");
  return Status::success();
}

Status check_animation(const GltfDocument& d, const GltfAnimation& a) {
  const std::string what = "glTF animation '" + a.name + "'";
  if (a.times.empty()) return Status::error(what + ": has no key times");
  for (std::size_t k = 0; k < a.times.size(); ++k) {
    if (!std::isfinite(a.times[k]) || a.times[k] < 0) return Status::error(what + ": a key time is negative or not finite");
    // stored as float32: successive keys must stay distinct there too
    if (k && !(static_cast<float>(a.times[k]) > static_cast<float>(a.times[k - 1])))
      return Status::error(what + ": key times must increase strictly");
  }
  for (const auto& w : a.weights) {
    if (w.node < 0 || w.node >= static_cast<int>(d.nodes.size()) || d.nodes[static_cast<std::size_t>(w.node)].mesh < 0)
      return Status::error(what + ": a weight track's node has no mesh");
    const auto& mesh = d.meshes[static_cast<std::size_t>(d.nodes[static_cast<std::size_t>(w.node)].mesh)];
    if (mesh.targets.empty() || w.values.size() != a.times.size() * mesh.targets.size())
      return Status::error(what + ": a weight track needs one weight per morph target and key time");
    for (Real v : w.values)
      if (!std::isfinite(v)) return Status::error(what + ": a weight is not finite");
  }
  for (const auto& r : a.rotations) {
    if (r.node < 0 || r.node >= static_cast<int>(d.nodes.size())) return Status::error(what + ": a rotation track's node is out of range");
    if (r.values.size() != a.times.size()) return Status::error(what + ": a rotation track needs one rotation per key time");
    for (const auto& q : r.values)
      if (!q.coeffs().allFinite() || std::abs(q.norm() - 1) > 1e-6) return Status::error(what + ": a rotation is not a unit quaternion");
  }
  return Status::success();
}

}  // namespace

Status encode_glb(const GltfDocument& d, std::string* glb) {
  for (std::size_t k = 0; k < d.meshes.size(); ++k)
    if (Status s = check_mesh(d.meshes[k], k); !s) return s;
  if (Status s = check_tree(d); !s) return s;
  for (const auto& a : d.animations)
    if (Status s = check_animation(d, a); !s) return s;

  Builder b;
  json root;
  root["asset"] = {{"version", "2.0"}, {"generator", d.generator}};
  if (Status s = parse_extras(d.extras_json, "glTF asset", &root["asset"]["extras"]); !s) return s;
  if (root["asset"]["extras"].is_null()) root["asset"].erase("extras");

  json meshes = json::array(), materials = json::array();
  for (std::size_t k = 0; k < d.meshes.size(); ++k) {
    const GltfMesh& m = d.meshes[k];
    json attributes = {{"POSITION", b.vec3(m.positions, true)}, {"NORMAL", b.vec3(m.normals, false)}};
    if (m.colours.cols()) attributes["COLOR_0"] = b.vec3(m.colours, false);
    json primitive = {{"attributes", attributes}, {"indices", b.indices(m.triangles)}, {"material", k}, {"mode", 4}};
    json mesh = {{"name", m.name}, {"primitives", json::array()}};
    json extras = json::object();
    if (Status s = parse_extras(m.extras_json, "glTF mesh '" + m.name + "'", &extras); !s) return s;
    if (!m.targets.empty()) {
      json targets = json::array(), names = json::array();
      for (const auto& t : m.targets) {
        json target = {{"POSITION", b.vec3(t.position_delta, true)}};
        if (t.normal_delta.cols()) target["NORMAL"] = b.vec3(t.normal_delta, false);
        targets.push_back(std::move(target));
        names.push_back(t.name);
      }
      primitive["targets"] = std::move(targets);
      mesh["weights"] = std::vector<double>(m.targets.size(), 0.0);
      extras["targetNames"] = std::move(names);  // the name convention Blender and three.js read
    }
    if (!extras.empty()) mesh["extras"] = std::move(extras);
    mesh["primitives"].push_back(std::move(primitive));
    meshes.push_back(std::move(mesh));
    const Vec3& c = m.material.base_colour;
    materials.push_back({{"name", m.material.name.empty() ? m.name : m.material.name},
                         {"pbrMetallicRoughness",
                          {{"baseColorFactor", {c.x(), c.y(), c.z(), 1.0}},
                           {"metallicFactor", m.material.metallic},
                           {"roughnessFactor", m.material.roughness}}}});
  }

  json nodes = json::array();
  for (const auto& n : d.nodes) {
    json node = {{"name", n.name}};
    if (n.mesh >= 0) node["mesh"] = n.mesh;
    if (!n.translation.isZero(0)) node["translation"] = {n.translation.x(), n.translation.y(), n.translation.z()};
    if (!n.children.empty()) node["children"] = n.children;
    json extras;
    if (Status s = parse_extras(n.extras_json, "glTF node '" + n.name + "'", &extras); !s) return s;
    if (!extras.is_null()) node["extras"] = std::move(extras);
    nodes.push_back(std::move(node));
  }

  json animations = json::array();
  for (const auto& a : d.animations) {
    json samplers = json::array(), channels = json::array();
    std::vector<float> t(a.times.begin(), a.times.end());
    const int input = b.floats(t, 1, "SCALAR", true);  // sampler inputs must carry min/max
    for (const auto& w : a.weights) {
      std::vector<float> v(w.values.begin(), w.values.end());
      samplers.push_back({{"input", input}, {"output", b.floats(v, 1, "SCALAR", false)}, {"interpolation", "LINEAR"}});
      channels.push_back({{"sampler", samplers.size() - 1}, {"target", {{"node", w.node}, {"path", "weights"}}}});
    }
    for (const auto& r : a.rotations) {
      std::vector<float> v;
      v.reserve(4 * r.values.size());
      for (const auto& q : r.values) {
        const Eigen::Quaternionf f = q.normalized().cast<float>();
        v.insert(v.end(), {f.x(), f.y(), f.z(), f.w()});  // glTF order: x, y, z, w
      }
      samplers.push_back({{"input", input}, {"output", b.floats(v, 4, "VEC4", false)}, {"interpolation", "LINEAR"}});
      channels.push_back({{"sampler", samplers.size() - 1}, {"target", {{"node", r.node}, {"path", "rotation"}}}});
    }
    animations.push_back({{"name", a.name}, {"samplers", samplers}, {"channels", channels}});
  }

  root["scene"] = 0;
  root["scenes"] = json::array({{{"nodes", d.roots}}});
  root["nodes"] = std::move(nodes);
  if (!meshes.empty()) {
    root["meshes"] = std::move(meshes);
    root["materials"] = std::move(materials);
  }
  if (!animations.empty()) root["animations"] = std::move(animations);
  std::string bin = b.bin();
  while (bin.size() % 4) bin.push_back('\0');
  if (!bin.empty()) {
    root["buffers"] = json::array({{{"byteLength", bin.size()}}});
    root["bufferViews"] = b.views();
    root["accessors"] = b.accessors();
  }
  std::string text = root.dump();
  while (text.size() % 4) text.push_back(' ');  // the JSON chunk is padded with spaces

  const std::uint64_t total = 12 + 8 + text.size() + (bin.empty() ? 0 : 8 + bin.size());
  if (total > UINT32_MAX) return Status::error("glTF: the file would exceed the 4 GiB a .glb can hold");
  auto u32 = [](std::string* out, std::uint32_t v) {
    for (int k = 0; k < 4; ++k) out->push_back(static_cast<char>((v >> (8 * k)) & 0xFF));
  };
  glb->clear();
  glb->reserve(total);
  u32(glb, 0x46546C67);  // "glTF"
  u32(glb, 2);
  u32(glb, static_cast<std::uint32_t>(total));
  u32(glb, static_cast<std::uint32_t>(text.size()));
  u32(glb, 0x4E4F534A);  // "JSON"
  glb->append(text);
  if (!bin.empty()) {
    u32(glb, static_cast<std::uint32_t>(bin.size()));
    u32(glb, 0x004E4942);  // "BIN\0"
    glb->append(bin);
  }
  return Status::success();
}

Status write_glb(const std::string& path, const GltfDocument& document) {
  std::string glb;
  if (Status s = encode_glb(document, &glb); !s) return Status::error(path + ": " + s.message);
  return write_file_atomically(path, glb);
}

}  // namespace physface
