#pragma once
// A FACS blendshape rig baked from the physics (issue 24): each shape is a settled equilibrium
// minus the relaxed face, written as a glTF morph target beside the eyes and teeth, the lower
// teeth on a jaw joint. Shared by `export-rig` and `animate -o clip.glb`.
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "physface/app/session.h"
#include "physface/io/gltf_io.h"

namespace physface {

struct BakedShape {
  std::string name;         // the morph target's name: "AU12_lip_corner_puller", "expression_happiness"
  ControlRequest request;   // what was settled
  Real jaw_deg = 0;         // the resolved jaw angle: the jaw joint's rotation at weight 1
  Matrix3X positions;       // the settled epidermis (3 x n_surface, the scene mesh's vertex order)
  std::string work;         // "1073 static iterations": for the report
};

/// "AU12_lip_corner_puller" (intensity 1) or "AU12_lip_corner_puller_x0.5".
std::string au_shape_name(const ActionUnit& au, Real intensity);
/// "expression_happiness", or "expression_happiness_x1.5" at another emphasis.
std::string expression_shape_name(const std::string& expression, Real emphasis);
/// A name for one script event's request: an expression, AU, muscle ("muscle_NAME_x0.6") or jaw
/// ("jaw_12deg").
std::string request_shape_name(const World& world, const ControlRequest& request);

/// Settles `request` from rest into `out`. False, with the one-line reason in *failure, when the
/// settle does not converge or leaves an element inverted (the caller exits 3); bad names throw
/// UsageError.
bool bake_shape(const World& world, const ControlRequest& request, const std::string& name, BakedShape* out,
                std::string* failure);

/// Positions the blend sum_k weights[k] * (shapes[k] - relaxed) + relaxed puts the skin at.
Matrix3X blend(const Matrix3X& relaxed, const std::vector<BakedShape>& shapes, const std::vector<Real>& weights);

/// RMS and largest distance between two position sets (cm).
struct ShapeError {
  Real rms = 0, max = 0;
};
ShapeError shape_error(const Matrix3X& a, const Matrix3X& b);

/// The rig: node "physface_head" holding "face" (the relaxed skin, one morph target per shape,
/// mesh extras targetJawDegrees), "eyes", "upper_teeth", "mouth_cavity" and "jaw" (at the hinge,
/// extras with its axis and range) with "lower_teeth" under it. The eyes and teeth exist for the
/// default face only. Node ids: kFaceNode and kJawNode (or -1 when there is no jaw).
GltfDocument rig_document(const World& world, const Matrix3X& relaxed, const std::vector<BakedShape>& shapes,
                          const nlohmann::json& asset_extras, int* jaw_node);
constexpr int kFaceNode = 1;

/// The provenance for asset.extras: physface's version, the scene, mesh, muscle and FACS files
/// with their SHA-256, the refinement and the solver.
nlohmann::json rig_provenance(const World& world);

}  // namespace physface
