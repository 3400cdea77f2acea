#pragma once
// glTF 2.0 binary (.glb) out: triangle meshes with vertex colours and morph targets, a node tree,
// and animations of morph weights and node rotations (issue 24's rig). Written with nlohmann-json:
// Debian 12's assimp 5.2.4 glTF2 exporter, tried on a mesh with one target, writes the target but
// not its name (no targetNames, so three.js and Blender see "0", "1", ...), no mesh weights, adds
// the FB_ngon_encoding extension, and we found no way through it to write extras or morph-weight
// animation tracks.
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "physface/core/status.h"
#include "physface/core/types.h"

namespace physface {

struct GltfMaterial {
  std::string name;
  Vec3 base_colour{0.8, 0.8, 0.8};  // linear RGB; multiplies the vertex colours when there are any
  Real roughness = 0.6;
  Real metallic = 0;
};

/// A morph target: offsets from the mesh's positions (and normals) at weight 1.
struct GltfMorphTarget {
  std::string name;
  Matrix3X position_delta;  // 3 x n
  Matrix3X normal_delta;    // 3 x n, or empty (then no target of the mesh has one)
};

struct GltfMesh {
  std::string name;
  Matrix3X positions;  // 3 x n
  Matrix3X normals;    // 3 x n, unit
  Matrix3X colours;    // 3 x n linear RGB 0..1, or empty
  Matrix3Xi triangles; // 3 x m, counter-clockwise seen from outside
  GltfMaterial material;
  std::vector<GltfMorphTarget> targets;
  std::string extras_json;  // a JSON object merged into mesh.extras (which holds targetNames), or empty
};

struct GltfNode {
  std::string name;
  int mesh = -1;                    // index into GltfDocument::meshes, or -1
  Vec3 translation = Vec3::Zero();  // relative to the parent
  std::vector<int> children;
  std::string extras_json;          // a JSON object, or empty
};

/// Keyframed tracks sharing one time axis (linear interpolation).
struct GltfAnimation {
  std::string name;
  std::vector<Real> times;  // seconds, strictly increasing
  struct Weights {
    int node = -1;              // a node with a mesh that has morph targets
    std::vector<Real> values;   // times.size() x the mesh's targets, one row per time
  };
  struct Rotations {
    int node = -1;
    std::vector<Eigen::Quaterniond> values;  // one per time
  };
  std::vector<Weights> weights;
  std::vector<Rotations> rotations;
};

struct GltfDocument {
  std::vector<GltfMesh> meshes;
  std::vector<GltfNode> nodes;
  std::vector<int> roots;            // the scene's top-level nodes
  std::vector<GltfAnimation> animations;
  std::string generator = "physface";
  std::string extras_json;           // a JSON object for asset.extras, or empty
};

/// Checks the document (sizes, finite values, ids in range, each node in one place of the tree)
/// and writes it as one .glb file through a temporary sibling and a rename: a failure leaves no file.
Status write_glb(const std::string& path, const GltfDocument& document);

/// The document's JSON and binary chunk, as write_glb writes them (for tests and tools).
Status encode_glb(const GltfDocument& document, std::string* glb);

}  // namespace physface
