#pragma once
// Private pieces of the renderer: geometry before and after lighting, the decor mesh builders
// and the backend interface. Buffers are kept between frames; clear() keeps their capacity so
// a steady scene does not allocate per frame.
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "physface/render/renderer.h"

namespace physface::render_internal {

using Vec3f = Eigen::Vector3f;

/// Triangles with per-vertex normals and base (diffuse) colours, not yet lit.
struct SolidMesh {
  std::vector<Vec3f> positions;
  std::vector<Vec3f> normals;    // unit, outward
  std::vector<Vec3f> colours;    // diffuse RGB 0..1
  std::vector<std::uint32_t> indices;  // 3 per triangle, counter-clockwise seen from outside
  Material material;
  bool unlit = false;            // colours are drawn as given, on both sides

  void clear() {
    positions.clear();
    normals.clear();
    colours.clear();
    indices.clear();
  }
  std::uint32_t n_vertices() const { return static_cast<std::uint32_t>(positions.size()); }
};

/// Lit triangles as the GL backend draws them: front and back colours per vertex.
struct TriangleBatch {
  std::vector<float> xyz;        // 3 per vertex
  std::vector<float> front_rgb;  // 3 per vertex, lit with the outward normal
  std::vector<float> back_rgb;   // 3 per vertex, lit with the inward normal and back_diffuse
  std::vector<std::uint32_t> indices;
  bool wireframe = false;        // part of the wireframe overlay (skin layers only)

  void clear() {
    xyz.clear();
    front_rgb.clear();
    back_rgb.clear();
    indices.clear();
  }
};

/// Everything the backend needs for one frame; owned by the Renderer and refilled each frame.
struct Frame {
  Eigen::Matrix4d view = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d projection = Eigen::Matrix4d::Identity();
  std::vector<TriangleBatch> batches;  // only the first n_batches are used this frame
  std::size_t n_batches = 0;
  const std::vector<LineSet>* lines = nullptr;
};

/// Area-weighted vertex normals of a triangle mesh: each triangle adds its unnormalised cross
/// product to its corners. Vertices on no triangle get +z.
void compute_vertex_normals(SolidMesh* mesh);

/// Scratch for boundary extraction, kept between frames.
struct BoundaryScratch {
  std::vector<std::array<std::uint32_t, 3>> edges;  // (low id, high id, tail of the directed edge)
  std::vector<std::int64_t> next;                   // boundary successor of each vertex, -1 if none
  std::vector<std::uint8_t> visited;
  std::vector<std::uint32_t> loop, best;
};

/// Fills `cap` (cleared first) with an unlit cone joining the longest boundary loop of `surface`
/// to a point behind the surface (against its mean normal). Nothing when there is no boundary.
void build_back_cap(const SolidMesh& surface, BoundaryScratch* scratch, SolidMesh* cap);

/// Per-vertex Blinn-Phong lighting (Gouraud: colours are interpolated across triangles).
void light_mesh(const SolidMesh& mesh, const Vec3& eye, const std::vector<Light>& lights,
                TriangleBatch* out);

/// Appends the decor's meshes (each cleared first): both eyeballs into `eyes`, both rows of teeth
/// into `teeth`, the cavity bowl into `cavity`. Disabled parts leave their mesh empty.
void build_decor_meshes(const FaceDecor& decor, SolidMesh* eyes, SolidMesh* teeth, SolidMesh* cavity);

/// A drawing backend behind Renderer.
class Backend {
 public:
  virtual ~Backend() = default;
  virtual Status draw(const Frame& frame, const RenderOptions& options, Image* out) = 0;
  virtual std::string description() const = 0;
  virtual int framebuffer_allocations() const = 0;
};

/// OSMesa (llvmpipe) backend; nullptr and *status set when no context can be created.
std::unique_ptr<Backend> make_osmesa_backend(Status* status);
/// Background-only backend.
std::unique_ptr<Backend> make_null_backend();

/// RGB 0..1 to an 8-bit channel value.
inline std::uint8_t to_byte(Real c) {
  const Real clamped = c < 0 ? 0 : (c > 1 ? 1 : c);
  return static_cast<std::uint8_t>(clamped * 255.0 + 0.5);
}

}  // namespace physface::render_internal
