#pragma once
// Drawing a simulated state: one code path for render, batch, demo, animate and the panel.
#include <memory>
#include <string>

#include "physface/app/session.h"
#include "physface/render/renderer.h"

namespace physface {

enum class DebugView { none, wireframe, layers, muscles, strain };
/// Parses none | wireframe | layers | muscles | strain; throws UsageError listing them.
DebugView parse_debug_view(const std::string& name);

struct ViewArgs {
  std::string view = "frontal";  // frontal | oblique | AZ,EL
  std::string size = "512x512";
  int supersample = 2;
  std::string debug = "none";
};

/// Draws a state of `world`; created once per process (the GL context lives in the Renderer).
/// The eyes, teeth and mouth cavity of the default face (the 468-vertex MediaPipe mesh, unrefined),
/// with the lower teeth on the jaw hinge; false for any other model.
bool default_face_decor(const World& world, FaceDecor* out);

class FaceView {
 public:
  /// Throws UsageError on a bad view, size or debug name, or when OSMesa cannot start.
  FaceView(const World& world, const ViewArgs& args);
  /// Renders the epidermis of `state` (jaw angle for the lower teeth from `controls`).
  Status draw(const SimState& state, const Controls& controls, Image* out);
  /// Changes the view (panel orbit); throws nothing, returns the error.
  Status set_view(const std::string& view);
  const RenderOptions& options() const { return options_; }
  RenderOptions& options() { return options_; }
  Renderer& renderer() { return *renderer_; }

 private:
  const World& world_;
  std::unique_ptr<Renderer> renderer_;
  RenderOptions options_;
  Camera camera_;
  FaceDecor decor_;
  bool has_decor_ = false;
  DebugView debug_ = DebugView::none;
  Vec3 centre_;
  Real size_ = 1;
  Matrix3X positions_, colours_;
  Matrix3X markings_;  // skin colours with brows, lips and lash lines (default face)
};

/// "WxH" -> width, height (16..4096); throws UsageError.
void parse_size(const std::string& text, int* width, int* height);

}  // namespace physface
