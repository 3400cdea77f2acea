#pragma once
// Off-screen renderer: Gouraud-shaded skin surfaces, debug line sets and the face decor
// (eyes, teeth, mouth cavity) drawn into an RGB image. Backends: "osmesa" (software OpenGL,
// no display needed) and "null" (draws nothing, for tests and pipelines without GL).
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "physface/core/status.h"
#include "physface/core/types.h"
#include "physface/render/camera.h"
#include "physface/render/face_decor.h"
#include "physface/render/image.h"

namespace physface {

/// A directional light, fixed in the world frame.
struct Light {
  Vec3 direction = Vec3::UnitZ();      // from the surface toward the light, world frame (normalised on use)
  Vec3 colour = Vec3(1.0, 1.0, 1.0);   // RGB intensity, 0..1 per channel
};

/// Blinn-Phong reflectance evaluated per vertex (Gouraud shading). Colours are linear RGB 0..1.
struct Material {
  Vec3 ambient = Vec3(0.22, 0.22, 0.24);        // fraction of the diffuse colour seen without direct light
  Vec3 diffuse = Vec3(0.85, 0.64, 0.52);        // reflectance: the skin colour
  Vec3 specular = Vec3(0.10, 0.10, 0.10);       // highlight reflectance
  Real shininess = 24;                          // Blinn-Phong exponent, 1..512
  Vec3 back_diffuse = Vec3(0.55, 0.22, 0.20);   // the inner side: mucosa seen inside the mouth and eye corners
};

/// Per-frame settings.
struct RenderOptions {
  int width = 512;                      // output pixels, 16..4096
  int height = 512;                     // output pixels, 16..4096
  int supersample = 2;                  // render at k x k the size and box-filter down, 1..4
  Vec3 background = Vec3(0.10, 0.11, 0.13);  // RGB 0..1
  std::vector<Light> lights;            // up to 8; none leaves only the ambient term
  Material skin;                        // material of surfaces that do not bring their own
  bool wireframe_overlay = false;       // draw the surfaces' triangle edges on top of the shading
  Vec3 wireframe_colour = Vec3(0.15, 0.12, 0.10);  // RGB 0..1

  /// False (with the reason in *why) when a field is out of range.
  bool is_valid(std::string* why) const;
};

/// 512 x 512, 2x supersampling, the skin material, and three lights in the x = 0 plane (key from
/// above the camera, fill from below, a soft top light) so a face symmetric about x = 0 renders
/// symmetrically in the frontal view.
RenderOptions default_render_options();

/// A triangulated surface to shade. Pointers are borrowed for the duration of render().
struct SurfaceLayer {
  const Matrix3X* positions = nullptr;       // (3 x n) vertex positions, world units (deformed)
  const Matrix3Xi* triangles = nullptr;      // (3 x m) vertex ids, counter-clockwise seen from outside
  const Matrix3X* vertex_colours = nullptr;  // optional (3 x n) RGB 0..1: replaces the diffuse colour
                                             // (strain maps, region maps)
  std::optional<Material> material;          // defaults to RenderOptions::skin
  bool close_back = false;  // cap the longest boundary loop (a face mask's outer rim) with a dark
                            // unlit cone behind the surface, so the eye and mouth openings never
                            // show the background through the open back of the mask
};

/// Unlit line segments for debug views (wireframes, lattice layers, muscle vectors).
struct LineSet {
  Matrix3X from;                 // (3 x k) segment starts, world units
  Matrix3X to;                   // (3 x k) segment ends
  Vec3 colour = Vec3(1, 1, 0);   // RGB 0..1
  float width = 1.5f;            // pixels of the output image
  bool on_top = false;           // draw over surfaces (no depth test), e.g. muscles inside the face
};

/// Everything drawn in one frame.
struct RenderScene {
  std::vector<SurfaceLayer> surfaces;
  std::vector<LineSet> lines;
  FaceDecor decor;
  Camera camera;
};

/// Counters to check that frames reuse the context and buffers.
struct RenderStats {
  std::int64_t frames = 0;           // successful render() calls
  int framebuffer_allocations = 0;   // times the drawing buffers were (re)sized
};

/// An off-screen renderer. The GL context is created once and reused for every frame; the
/// drawing buffers are reallocated only when the image size or supersampling changes.
/// Not thread-safe: use one Renderer per thread.
class Renderer {
 public:
  /// `backend` is "osmesa" or "null". On failure returns nullptr and sets *status.
  static std::unique_ptr<Renderer> create(const std::string& backend, Status* status);
  /// The accepted backend names.
  static std::vector<std::string> backend_names();

  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Draws `scene` into *out (resized to options.width x options.height). Fails on invalid
  /// options, a null or mismatched surface array, or an out-of-range triangle id.
  Status render(const RenderScene& scene, const RenderOptions& options, Image* out);

  /// "osmesa" or "null".
  const std::string& backend() const;
  /// One line naming the backend and, for OSMesa, the GL renderer and version.
  std::string description() const;
  const RenderStats& stats() const;

 private:
  struct Impl;
  explicit Renderer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace physface
