// physface export-rig: a FACS blendshape rig baked from the physics, as one glTF 2.0 binary. No GL.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "app/commands.h"
#include "app/output_files.h"
#include "app/rig_bake.h"

namespace physface {

namespace fs = std::filesystem;

namespace {

std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// "a,b,c", "all" or "none" -> items of `table`, in the list's order, each once. `find` reads one
// item (and throws UsageError naming it), `label` names an item in the duplicate message.
template <class T, class Find, class Label>
std::vector<const T*> pick_list(const std::string& option, const std::string& text, const std::vector<T>& table,
                                const Find& find, const Label& label, const std::string& no_items) {
  std::vector<const T*> out;
  if (text == "all") {
    for (const T& x : table) out.push_back(&x);
    return out;
  }
  if (text == "none") return out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    const T* x = find(item);
    if (std::find(out.begin(), out.end(), x) != out.end()) throw UsageError{option + ": " + label(*x) + " is listed twice"};
    out.push_back(x);
  }
  if (out.empty()) throw UsageError{option + " '" + text + "': " + no_items};
  return out;
}

// "1,2,12": the AUs of the table
std::vector<const ActionUnit*> parse_au_list(const std::string& text, const FacsTable& facs) {
  auto find = [&](const std::string& item) {
    ControlRequest::Au a;
    if (Status s = parse_au_arg(item, &a); !s || item.find(':') != std::string::npos)
      throw UsageError{"--aus '" + text + "': '" + item + "' is not an action unit number (expected a list like 1,2,12, or all)"};
    const ActionUnit* au = facs.find_au(a.id);
    if (!au) {
      for (const auto& [id, why] : facs.unexpressed)
        if (id == a.id) throw UsageError{"--aus: AU " + std::to_string(a.id) + " cannot be baked: " + why};
      throw UsageError{"--aus: AU " + std::to_string(a.id) + " is not in the FACS table (" + facs.au_list() + ")"};
    }
    return au;
  };
  return pick_list("--aus", text, facs.aus, find, [](const ActionUnit& au) { return "AU " + std::to_string(au.id); },
                   "no action units (use none for no AU targets)");
}

// "happiness,anger": the expressions of the table
std::vector<const ExpressionDef*> parse_expression_list(const std::string& text, const FacsTable& facs) {
  auto find = [&](const std::string& item) {
    ControlRequest::Expr x;
    if (Status s = parse_expression_arg(item, &x); !s || item.find(':') != std::string::npos)
      throw UsageError{"--expressions '" + text + "': '" + item + "' is not an expression name"};
    const ExpressionDef* e = facs.find_expression(x.name);
    if (!e) throw UsageError{"--expressions: unknown expression '" + x.name + "' (" + facs.expression_list() + ")"};
    return e;
  };
  return pick_list("--expressions", text, facs.expressions, find,
                   [](const ExpressionDef& e) { return "'" + e.name + "'"; },
                   "no expressions (use none for no expression targets)");
}

}  // namespace

Runner add_export_rig(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "export-rig", "bake a FACS blendshape rig from the physics: one glTF 2.0 .glb with a morph target per AU and expression");
  auto args = std::make_shared<SceneArgs>();
  auto out = std::make_shared<std::string>();
  auto aus = std::make_shared<std::string>("all");
  auto expressions = std::make_shared<std::string>("all");
  auto intensity = std::make_shared<double>(1.0);
  auto refine = std::make_shared<int>(-1);
  args->add(sub);
  sub->add_option("-o,--output", *out, "the rig, a .glb file")->required();
  sub->add_option("--aus", *aus, "action units to bake, a list like 1,2,12 (all: every AU the FACS table expresses; none)")
      ->capture_default_str();
  sub->add_option("--expressions", *expressions, "expressions to bake at emphasis 1, a list like happiness,anger (all; none)")
      ->capture_default_str();
  sub->add_option("--intensity", *intensity, "the AU targets' intensity, in (0, 2]: weight 1 in the rig is this intensity")
      ->capture_default_str();
  sub->add_option("--refine", *refine, "midpoint subdivisions of the face before building (the scene's scene.refine)");
  return [=] {
    const auto t0 = std::chrono::steady_clock::now();
    if (lower_extension(*out) != ".glb") throw UsageError{*out + ": export-rig writes glTF binary; name the output .glb"};
    check_output_directory(*out);
    if (!(*intensity > 0 && *intensity <= kMaxIntensity))
      throw UsageError{"--intensity must lie in (0, " + std::to_string(static_cast<int>(kMaxIntensity)) + "]"};
    SceneArgs scene = *args;
    if (*refine >= 0) scene.set.push_back("scene.refine=" + std::to_string(*refine));
    World w;
    load_world_or_throw(scene, &w);
    print_warnings(w);
    const auto au_list = parse_au_list(*aus, w.facs);
    const auto expression_list = parse_expression_list(*expressions, w.facs);
    if (au_list.empty() && expression_list.empty()) throw UsageError{"--aus none --expressions none: nothing to bake"};

    std::string failure;
    BakedShape relaxed;
    if (!bake_shape(w, ControlRequest{}, "relaxed", &relaxed, &failure)) {
      std::cerr << "physface: " << failure << "\n";
      return 3;
    }
    std::vector<BakedShape> shapes;
    auto bake = [&](const ControlRequest& request, const std::string& name) {
      BakedShape s;
      if (!bake_shape(w, request, name, &s, &failure)) return false;
      std::cout << "  " << std::left << std::setw(36) << name << " " << s.work << ", largest motion " << std::fixed
                << std::setprecision(3) << shape_error(s.positions, relaxed.positions).max << " cm\n"
                << std::defaultfloat;
      shapes.push_back(std::move(s));
      return true;
    };
    for (const ActionUnit* au : au_list) {
      ControlRequest r;
      r.aus.push_back({au->id, *intensity});
      if (!bake(r, au_shape_name(*au, 1.0))) {
        std::cerr << "physface: " << failure << "\n";
        return 3;
      }
    }
    const std::size_t n_au_shapes = shapes.size();
    for (const ExpressionDef* e : expression_list) {
      ControlRequest r;
      r.expressions.push_back({e->name, 1.0});
      if (!bake(r, expression_shape_name(e->name, 1.0))) {
        std::cerr << "physface: " << failure << "\n";
        return 3;
      }
    }

    // how far a linear blend of the AU targets falls from each simulated expression: weight of
    // AU k = its intensity in the expression / the targets' intensity
    nlohmann::json blends = nlohmann::json::array();
    std::vector<BakedShape> au_shapes(shapes.begin(), shapes.begin() + static_cast<std::ptrdiff_t>(n_au_shapes));
    for (std::size_t k = n_au_shapes; k < shapes.size(); ++k) {
      const ExpressionDef* e = expression_list[k - n_au_shapes];
      std::vector<Real> weights(au_list.size(), 0.0);
      std::vector<int> missing;
      for (const auto& a : e->aus) {
        std::size_t j = 0;
        while (j < au_list.size() && au_list[j]->id != a.au) ++j;
        if (j == au_list.size()) missing.push_back(a.au);
        else weights[j] += a.intensity / *intensity;
      }
      std::sort(missing.begin(), missing.end());
      const Matrix3X sum = blend(relaxed.positions, au_shapes, weights);
      const ShapeError err = shape_error(sum, shapes[k].positions);
      const ShapeError motion = shape_error(shapes[k].positions, relaxed.positions);
      nlohmann::json j = {{"expression", e->name}, {"rms_cm", err.rms}, {"max_cm", err.max},
                          {"expression_rms_motion_cm", motion.rms}, {"relative_rms", err.rms / std::max(motion.rms, 1e-12)}};
      if (!missing.empty()) j["aus_not_baked"] = missing;
      blends.push_back(j);
    }

    nlohmann::json extras = {{"physface", rig_provenance(w)}};
    extras["physface"]["au_intensity"] = *intensity;
    extras["physface"]["expression_emphasis"] = 1.0;
    if (!blends.empty()) extras["physface"]["linear_blend_error"] = blends;
    int jaw_node = -1;
    const GltfDocument doc = rig_document(w, relaxed.positions, shapes, extras, &jaw_node);
    if (Status s = write_glb(*out, doc); !s) throw UsageError{s.message};

    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::cout << "wrote " << *out << ": " << w.model.n_surface << " vertices, " << shapes.size() << " morph targets ("
              << n_au_shapes << " AUs at intensity " << *intensity << ", " << shapes.size() - n_au_shapes
              << " expressions)" << (jaw_node >= 0 ? ", eyes, teeth and the jaw joint" : "") << std::fixed
              << std::setprecision(1) << "; wall " << wall << " s\n";
    if (!blends.empty()) {
      std::cout << "linear blend of the AU targets against the simulated expression (RMS / max over the vertices):\n";
      for (const auto& b : blends) {
        std::cout << "  " << std::left << std::setw(10) << b["expression"].get<std::string>() << std::right << std::fixed
                  << std::setprecision(3) << " " << b["rms_cm"].get<double>() << " / " << b["max_cm"].get<double>()
                  << " cm (" << std::setprecision(0) << 100 * b["relative_rms"].get<double>() << "% of its RMS motion)";
        if (b.contains("aus_not_baked")) std::cout << ", AUs not baked: " << b["aus_not_baked"].dump();
        std::cout << "\n";
      }
    }
    return 0;
  };
}

}  // namespace physface
