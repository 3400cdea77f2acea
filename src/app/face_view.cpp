#include "app/face_view.h"

#include <algorithm>
#include <cstdio>

namespace physface {

DebugView parse_debug_view(const std::string& name) {
  if (name == "none") return DebugView::none;
  if (name == "wireframe") return DebugView::wireframe;
  if (name == "layers") return DebugView::layers;
  if (name == "muscles") return DebugView::muscles;
  if (name == "strain") return DebugView::strain;
  throw UsageError{"--debug '" + name + "': expected none, wireframe, layers, muscles or strain"};
}

void parse_size(const std::string& text, int* w, int* h) {
  int a = 0, b = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &a, &x, &b, &extra) != 3 || (x != 'x' && x != 'X'))
    throw UsageError{"--size '" + text + "': expected WIDTHxHEIGHT, e.g. 512x512"};
  if (a < 16 || b < 16 || a > 4096 || b > 4096)
    throw UsageError{"--size '" + text + "': width and height must lie in 16..4096"};
  *w = a;
  *h = b;
}

bool default_face_decor(const World& world, FaceDecor* out) {
  // the MediaPipe mesh's 468 vertices, or a refinement of it (whose first 468 vertices are the input's)
  const auto& parents = world.model.surface.midpoint_of;
  const auto input_vertices = parents.empty() ? world.model.n_surface
                                              : std::count_if(parents.begin(), parents.end(),
                                                              [](const auto& p) { return p[0] < 0; });
  if (input_vertices != 468 || world.scene.kind != SceneKind::face) return false;
  Status s;
  *out = make_face_decor(world.model.surface.vertices, mediapipe_face_feature_ids(), &s);
  if (!s.ok) return false;
  if (world.model.has_eyes) {  // the balls the lids slide over, from the muscle file's rings
    out->eyes = true;
    out->eye_centre = {world.model.eyes.eye[0].centre, world.model.eyes.eye[1].centre};
    out->eye_radius = world.model.eyes.eye[0].radius;
    out->iris_radius = world.model.eyes.iris_radius;
    out->gaze = world.model.eyes.gaze;
  }
  if (world.model.has_jaw) {
    out->jaw_pivot = world.model.jaw_pivot;
    out->jaw_axis = world.model.jaw_axis;
  }
  return true;
}

FaceView::FaceView(const World& world, const ViewArgs& args) : world_(world) {
  debug_ = parse_debug_view(args.debug);
  options_ = default_render_options();
  parse_size(args.size, &options_.width, &options_.height);
  if (args.supersample < 1 || args.supersample > 4)
    throw UsageError{"--supersample " + std::to_string(args.supersample) + ": must lie in 1..4"};
  options_.supersample = args.supersample;
  options_.wireframe_overlay = debug_ == DebugView::wireframe;
  bounding_centre_and_size(world.model.surface.vertices, &centre_, &size_);
  if (Status s = set_view(args.view); !s) throw UsageError{s.message};
  // eyes and teeth need the default face's landmarks
  has_decor_ = default_face_decor(world, &decor_);
  // brows, lips and lash lines painted on the skin (the default face's landmarks, like the decor)
  if (has_decor_) markings_ = skin_marking_colours(world.model.surface, mediapipe_skin_marking_ids(), options_.skin.diffuse);
  Status s;
  renderer_ = Renderer::create("osmesa", &s);
  if (!renderer_) throw UsageError{"cannot start off-screen rendering: " + s.message};
}

Status FaceView::set_view(const std::string& view) {
  Status s;
  Camera c = camera_preset(view, centre_, size_, &s);
  if (!s) return s;
  camera_ = c;
  return Status::success();
}

namespace {

Vec3 layer_colour(SpringLayer l) {
  switch (l) {
    case SpringLayer::epidermis: return {0.95, 0.85, 0.75};
    case SpringLayer::dermis: return {0.95, 0.45, 0.35};
    case SpringLayer::subcutaneous: return {0.95, 0.85, 0.25};
    case SpringLayer::muscle: return {0.35, 0.65, 0.95};
    case SpringLayer::lattice: return {0.8, 0.8, 0.8};
  }
  return {1, 1, 1};
}

}  // namespace

Status FaceView::draw(const SimState& state, const Controls& controls, Image* out) {
  const FaceModel& m = world_.model;
  positions_ = state.x.leftCols(m.n_surface);
  RenderScene scene;
  scene.camera = camera_;
  if (has_decor_) {
    scene.decor = decor_;
    scene.decor.jaw_angle_deg = controls.jaw_deg;
  }
  SurfaceLayer skin{&positions_, &m.surface.triangles, has_decor_ && debug_ == DebugView::none ? &markings_ : nullptr,
                    std::nullopt, has_decor_};
  if (debug_ == DebugView::strain) {
    // colour each vertex by the largest |strain| of the springs that touch it: blue 0 -> red 0.5+
    std::vector<Real> worst(m.n_surface, 0.0);
    for (Index k = 0; k < m.n_springs; ++k) {
      const Real len = (state.x.col(m.spring_j[k]) - state.x.col(m.spring_i[k])).norm();
      const Real e = std::abs(len - m.spring_rest[k]) / m.spring_rest[k];
      for (Index n : {m.spring_i[k], m.spring_j[k]})
        if (n < m.n_surface) worst[n] = std::max(worst[n], e);
    }
    colours_.resize(3, m.n_surface);
    for (Index v = 0; v < m.n_surface; ++v) {
      const Real t = std::clamp<Real>(worst[v] / 0.5, 0, 1);
      colours_.col(v) = Vec3(t, 0.25 + 0.5 * (1 - std::abs(2 * t - 1)), 1 - t);
    }
    skin.vertex_colours = &colours_;
  }
  if (debug_ != DebugView::layers) scene.surfaces.push_back(skin);
  if (debug_ == DebugView::layers) {
    for (int l = 0; l < kNumSpringLayers; ++l) {
      LineSet ls;
      std::vector<Index> ks;
      for (Index k = 0; k < m.n_springs; ++k)
        if (static_cast<int>(m.spring_layer[k]) == l) ks.push_back(k);
      if (ks.empty()) continue;
      ls.from.resize(3, static_cast<Index>(ks.size()));
      ls.to.resize(3, static_cast<Index>(ks.size()));
      for (std::size_t q = 0; q < ks.size(); ++q) {
        ls.from.col(static_cast<Index>(q)) = state.x.col(m.spring_i[ks[q]]);
        ls.to.col(static_cast<Index>(q)) = state.x.col(m.spring_j[ks[q]]);
      }
      ls.colour = layer_colour(static_cast<SpringLayer>(l));
      ls.width = 1.0f;
      scene.lines.push_back(std::move(ls));
    }
  }
  if (debug_ == DebugView::muscles) {
    // each driven fascia node: a segment from its rest position to its current target
    LineSet pull;
    pull.colour = {0.9, 0.15, 0.1};
    pull.width = 2.0f;
    pull.on_top = true;
    const Index nd = static_cast<Index>(m.drives.size());
    pull.from.resize(3, nd);
    pull.to.resize(3, nd);
    for (Index d = 0; d < nd; ++d) {
      pull.from.col(d) = m.node_rest.col(m.drives[d].node);
      pull.to.col(d) = state.drive_target.col(d);
    }
    scene.lines.push_back(std::move(pull));
    // zones: the driven nodes as short ticks along the surface normal direction (small crosses)
    LineSet zone;
    zone.colour = {0.2, 0.8, 0.3};
    zone.width = 1.0f;
    zone.on_top = true;
    zone.from.resize(3, 3 * nd);
    zone.to.resize(3, 3 * nd);
    const Real r = 0.06;
    for (Index d = 0; d < nd; ++d)
      for (int a = 0; a < 3; ++a) {
        const Vec3 p = m.node_rest.col(m.drives[d].node);
        Vec3 e = Vec3::Zero();
        e[a] = r;
        zone.from.col(3 * d + a) = p - e;
        zone.to.col(3 * d + a) = p + e;
      }
    scene.lines.push_back(std::move(zone));
  }
  return renderer_->render(scene, options_, out);
}

}  // namespace physface
