#include "physface/io/muscle_io.h"

#include <charconv>

#include <algorithm>

#include "io/toml_reader_internal.h"

namespace physface {

namespace {

// an action unit key: the whole key a decimal number 1..100 ("12abc" and "012" are not AU 12)
bool parse_au_number(const std::string& key, int* id) {
  int v = 0;
  const auto [end, ec] = std::from_chars(key.data(), key.data() + key.size(), v);
  if (ec != std::errc() || end != key.data() + key.size() || v < 1 || v > 100 || std::to_string(v) != key) return false;
  *id = v;
  return true;
}

}  // namespace

namespace {

// a point given as coordinates, a surface vertex, or the mean of several vertices
Vec3 read_point(TomlTable& t, const FaceModel& model, const std::string& key, bool bone, bool required) {
  const std::string vkey = key + "_vertex", vskey = key + "_vertices";
  auto vertex_point = [&](Index v, const toml::node& n, const std::string& k) -> Vec3 {
    if (v < 0 || v >= model.n_surface)
      t.fail(n, k, "vertex " + std::to_string(v) + " is not a landmark of the mesh (0.." + std::to_string(model.n_surface - 1) + ")");
    if (bone) {
      if (model.vertex_bone[v] < 0) t.fail(n, k, "vertex " + std::to_string(v) + " has no bone node under it");
      return model.node_rest.col(model.vertex_bone[v]);
    }
    return model.surface.vertices.col(v);
  };
  if (t.has(vkey)) {
    const toml::node* n = t.node(vkey);
    const Index v = t.integer(vkey, -1);
    return vertex_point(v, *n, vkey);
  }
  if (t.has(vskey)) {
    const toml::node* n = t.node(vskey);
    const auto ids = t.index_list(vskey);
    if (ids.empty()) t.fail(*n, vskey, "needs at least one vertex");
    Vec3 p = Vec3::Zero();
    for (Index v : ids) p += vertex_point(v, *n, vskey);
    return p / static_cast<Real>(ids.size());
  }
  if (t.has(key)) return t.vec3(key, Vec3::Zero());
  if (required) t.fail_table("needs '" + key + "', '" + vkey + "' or '" + vskey + "'");
  return Vec3::Zero();
}

}  // namespace

Status load_muscle_set(const std::string& path, const FaceModel& model, MuscleSetSpec* out) {
  toml::table root;
  if (Status s = parse_toml_file(path, &root); !s) return s;
  MuscleSetSpec spec;
  spec.source = path;
  try {
    TomlTable top(path, root, "");
    spec.drive_stiffness = top.real("drive_stiffness", spec.drive_stiffness, 0.0, {}, true);
    if (top.has("jaw")) {
      TomlTable j = top.sub("jaw");
      spec.jaw.enabled = j.boolean("enabled", true);
      spec.jaw.pivot = read_point(j, model, "pivot", false, true);
      spec.jaw.pivot += j.vec3("pivot_offset", Vec3::Zero());
      spec.jaw.axis = j.vec3("axis", spec.jaw.axis);
      if (spec.jaw.axis.norm() == 0) j.fail(*j.node("axis"), "axis", "must be non-zero");
      spec.jaw.min_deg = j.real("min_deg", spec.jaw.min_deg, -45.0, 45.0);
      spec.jaw.max_deg = j.real("max_deg", spec.jaw.max_deg, -45.0, 60.0);
      spec.jaw.blend = j.real("blend", spec.jaw.blend, 0.0);
      if (!(spec.jaw.max_deg > spec.jaw.min_deg)) j.fail_table("max_deg must exceed min_deg");
      const toml::node* rn = j.has("region") ? j.raw().get("region") : nullptr;
      spec.jaw.region = j.index_list("region");
      for (Index v : spec.jaw.region)
        if (v < 0 || v >= model.n_surface)
          j.fail(*rn, "region", "vertex " + std::to_string(v) + " is outside the mesh (0.." + std::to_string(model.n_surface - 1) + ")");
      j.done();
    }
    if (top.has("eyes")) {
      TomlTable e = top.sub("eyes");
      spec.eyes.enabled = e.boolean("enabled", true);
      spec.eyes.contact_stiffness = e.real("contact_stiffness", spec.eyes.contact_stiffness, 0.0, 1000.0);
      for (const char* key : {"right_ring", "left_ring"}) {
        const toml::node* rn = e.node(key);
        if (!rn) e.fail_table(std::string("needs '") + key + "' (the eye opening's contour, surface vertex ids)");
        auto ids = e.index_list(key);
        if (ids.size() < 3) e.fail(*rn, key, "needs at least 3 vertex ids");
        for (Index v : ids)
          if (v < 0 || v >= model.n_surface)
            e.fail(*rn, key, "vertex " + std::to_string(v) + " is outside the mesh (0.." + std::to_string(model.n_surface - 1) + ")");
        (std::string(key) == "right_ring" ? spec.eyes.right_ring : spec.eyes.left_ring) = std::move(ids);
      }
      e.done();
    }
    if (const toml::node* mn = top.node("muscle")) {
      const toml::array* arr = mn->as_array();
      if (!arr) top.fail(*mn, "muscle", "expected [[muscle]] tables");
      for (std::size_t k = 0; k < arr->size(); ++k) {
        const toml::table* tt = arr->get(k)->as_table();
        if (!tt) top.fail(*mn, "muscle", "expected [[muscle]] tables");
        TomlTable t(path, *tt, "muscle[" + std::to_string(k) + "]");
        MuscleSpec m;
        m.source = toml_where(path, tt->source());
        m.name = t.string("name", "");
        if (m.name.empty()) t.fail_table("needs a 'name'");
        for (char ch : m.name)
          if (!(std::islower(static_cast<unsigned char>(ch)) || std::isdigit(static_cast<unsigned char>(ch)) || ch == '_'))
            t.fail(*t.node("name"), "name", "'" + m.name + "' must be snake_case (a-z, 0-9, _)");
        const std::string type = t.string("type", "linear", {"linear", "sheet", "sphincter"});
        m.type = type == "linear" ? MuscleType::linear : type == "sheet" ? MuscleType::sheet : MuscleType::sphincter;
        m.strength = t.real("strength", m.strength, 0.0, 2.0);
        m.radius = t.real("radius", m.radius, 0.0, {}, true);
        m.on_jaw = t.boolean("on_jaw", false);
        if (m.type == MuscleType::linear || m.type == MuscleType::sheet) {
          m.attachment = read_point(t, model, "attachment", false, true);
          m.emergence = read_point(t, model, "emergence", true, true);
          m.emergence += t.vec3("emergence_offset", Vec3::Zero());
          m.zone_deg = t.real("zone_deg", 0.0, 0.0, 90.0);
          if (t.has("max_displacement")) {
            // authored as the attachment's travel at full contraction: strength = travel / |m_i|
            if (t.has("strength")) t.fail_table("give either 'strength' or 'max_displacement', not both");
            const Real travel = t.real("max_displacement", 1.0, 0.0, {}, true);
            const Real length = (m.emergence - m.attachment).norm();
            if (length > 0) m.strength = travel / length;
            // no muscle drags skin across a quarter of the face (the default face's largest travel
            // is 3.3 cm of its 21 cm): beyond that a value is a typo, and it would tear the lattice
            const Real size = model.node_rest.size() ? (model.node_rest.rowwise().maxCoeff() - model.node_rest.rowwise().minCoeff()).norm() : 0.0;
            if (travel > 0.25 * size) {
              std::ostringstream why;
              why << travel << " is more than a quarter of the face's size (" << size << ", so at most " << 0.25 * size << ")";
              t.fail(*t.node("max_displacement"), "max_displacement", why.str());
            }
          }
        }
        if (m.type == MuscleType::sheet) {
          m.attachment_end = read_point(t, model, "attachment_end", false, true);
          m.length = t.real("length", m.length, 0.0, {}, true);
        }
        if (m.type == MuscleType::sphincter) {
          m.centre = read_point(t, model, "centre", false, true);
          m.centre += t.vec3("centre_offset", Vec3::Zero());
          m.semi_x = t.real("semi_x", m.semi_x, 0.0, {}, true);
          m.semi_y = t.real("semi_y", m.semi_y, 0.0, {}, true);
        }
        t.mark_used("description");
        t.mark_used("waters_name");
        t.done();
        spec.muscles.push_back(m);
      }
    }
    top.done();
  } catch (const TomlError& e) {
    return Status::error(e.message);
  }
  *out = std::move(spec);
  return Status::success();
}

Status load_facs_table(const std::string& path, const MuscleRig& rig, FacsTable* out) {
  toml::table root;
  if (Status s = parse_toml_file(path, &root); !s) return s;
  FacsTable table;
  table.source = path;
  try {
    TomlTable top(path, root, "");
    auto read_muscles = [&](TomlTable& t, std::vector<MuscleWeight>* out_w) {
      if (!t.has("muscles")) return;
      TomlTable mt = t.sub("muscles");
      for (const auto& [k, v] : mt.raw()) {
        const std::string name(k.str());
        const Index i = rig.find(name);
        if (i < 0) {
          std::string names;
          for (const auto& n : rig.names) names += (names.empty() ? "" : ", ") + n;
          mt.fail(v, name, "unknown muscle (valid: " + names + ")");
        }
        out_w->push_back({i, mt.real(name, 0.0, 0.0, 2.0)});
      }
      mt.done();
    };
    if (top.has("au")) {
      TomlTable aus = top.sub("au");
      for (const auto& [k, v] : aus.raw()) {
        const std::string key(k.str());
        int id = 0;
        if (!parse_au_number(key, &id)) aus.fail(v, key, "action units are keyed by their number (1..100)");
        TomlTable t = aus.sub(key);
        ActionUnit au;
        au.id = id;
        au.name = t.string("name", "AU " + key);
        au.jaw_deg = t.real("jaw_deg", 0.0, -45.0, 60.0);
        read_muscles(t, &au.muscles);
        t.mark_used("note");
        t.done();
        if (au.muscles.empty() && au.jaw_deg == 0) t.fail_table("needs 'muscles' or 'jaw_deg'");
        table.aus.push_back(au);
      }
      aus.done();
      std::sort(table.aus.begin(), table.aus.end(), [](const auto& a, const auto& b) { return a.id < b.id; });
    }
    if (top.has("unexpressed")) {
      TomlTable un = top.sub("unexpressed");
      for (const auto& [k, v] : un.raw()) {
        const std::string key(k.str());
        int id = 0;
        if (!parse_au_number(key, &id)) un.fail(v, key, "action units are keyed by their number (1..100)");
        table.unexpressed.emplace_back(id, un.string(key, ""));
      }
      un.done();
    }
    if (top.has("expression")) {
      TomlTable ex = top.sub("expression");
      for (const auto& [k, v] : ex.raw()) {
        const std::string name(k.str());
        TomlTable t = ex.sub(name);
        ExpressionDef def;
        def.name = name;
        def.prototype = t.string("prototype", "");
        def.jaw_deg = t.real("jaw_deg", 0.0, -45.0, 60.0);
        if (t.has("aus")) {
          TomlTable at = t.sub("aus");
          for (const auto& [ak, av] : at.raw()) {
            const std::string akey(ak.str());
            int id = 0;
            if (!parse_au_number(akey, &id)) at.fail(av, akey, "action units are keyed by their number (1..100)");
            if (!table.find_au(id))
              at.fail(av, akey, "action unit " + akey + " is not in the [au] table (valid: " + table.au_list() + ")");
            def.aus.push_back({id, at.real(akey, 0.0, 0.0, kMaxIntensity)});
          }
          at.done();
        }
        read_muscles(t, &def.muscles);
        t.mark_used("note");
        t.done();
        table.expressions.push_back(def);
      }
      ex.done();
      std::sort(table.expressions.begin(), table.expressions.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
    }
    top.done();
  } catch (const TomlError& e) {
    return Status::error(e.message);
  }
  *out = std::move(table);
  return Status::success();
}

}  // namespace physface
