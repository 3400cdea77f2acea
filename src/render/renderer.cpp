// Renderer front end: validates the scene, builds and lights the geometry on the CPU (Gouraud
// shading, normals from the deformed positions each frame) and hands it to a backend.
#include "physface/render/renderer.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "render_internal.h"

namespace physface {

using render_internal::Backend;
using render_internal::Frame;
using render_internal::SolidMesh;
using render_internal::TriangleBatch;

namespace {

constexpr int kMinSize = 16, kMaxSize = 4096;
constexpr int kMaxSupersampledSize = 8192;  // keeps the colour + depth buffers under 512 MB
constexpr std::size_t kMaxLights = 8;

bool in_unit_range(const Vec3& c) { return c.allFinite() && c.minCoeff() >= 0 && c.maxCoeff() <= 1; }

bool material_is_valid(const Material& m, const std::string& name, std::string* why) {
  auto fail = [&](const std::string& message) {
    if (why) *why = name + ": " + message;
    return false;
  };
  if (!in_unit_range(m.ambient)) return fail("ambient must be RGB in 0..1");
  if (!in_unit_range(m.diffuse)) return fail("diffuse must be RGB in 0..1");
  if (!in_unit_range(m.specular)) return fail("specular must be RGB in 0..1");
  if (!in_unit_range(m.back_diffuse)) return fail("back_diffuse must be RGB in 0..1");
  if (!(m.shininess >= 1 && m.shininess <= 512)) return fail("shininess must be in 1..512");
  return true;
}

class NullBackend final : public Backend {
 public:
  Status draw(const Frame&, const RenderOptions& options, Image* out) override {
    const std::uint8_t r = render_internal::to_byte(options.background.x());
    const std::uint8_t g = render_internal::to_byte(options.background.y());
    const std::uint8_t b = render_internal::to_byte(options.background.z());
    for (std::size_t i = 0; i < out->rgb.size(); i += 3) {
      out->rgb[i] = r;
      out->rgb[i + 1] = g;
      out->rgb[i + 2] = b;
    }
    return Status::success();
  }
  std::string description() const override { return "null: draws only the background"; }
  int framebuffer_allocations() const override { return 0; }
};

Status check_layer(const SurfaceLayer& layer, std::size_t index) {
  const std::string name = "surface layer " + std::to_string(index);
  if (!layer.positions || !layer.triangles) return Status::error(name + ": positions and triangles are required");
  const Index n = static_cast<Index>(layer.positions->cols());
  if (!layer.positions->allFinite()) return Status::error(name + ": positions contain NaN or Inf");
  if (layer.vertex_colours && layer.vertex_colours->cols() != layer.positions->cols())
    return Status::error(name + ": " + std::to_string(layer.vertex_colours->cols()) + " vertex colours for " +
                         std::to_string(n) + " vertices");
  const Matrix3Xi& tris = *layer.triangles;
  for (Eigen::Index t = 0; t < tris.cols(); ++t)
    for (int k = 0; k < 3; ++k)
      if (tris(k, t) < 0 || tris(k, t) >= n)
        return Status::error(name + ": triangle " + std::to_string(t) + " has vertex id " +
                             std::to_string(tris(k, t)) + " outside 0.." + std::to_string(n - 1));
  if (layer.material) {
    std::string why;
    if (!material_is_valid(*layer.material, name + " material", &why)) return Status::error(why);
  }
  return Status::success();
}

// the layer's current positions, colours and triangles, with normals from these positions
void fill_layer_mesh(const SurfaceLayer& layer, const Material& material, SolidMesh* mesh) {
  mesh->clear();
  const Eigen::Index n = layer.positions->cols();
  const Vec3 diffuse = material.diffuse;
  for (Eigen::Index v = 0; v < n; ++v) {
    mesh->positions.push_back(layer.positions->col(v).cast<float>());
    const Vec3 colour = layer.vertex_colours ? Vec3(layer.vertex_colours->col(v).cwiseMax(0.0).cwiseMin(1.0))
                                             : diffuse;
    mesh->colours.push_back(colour.cast<float>());
  }
  const Matrix3Xi& tris = *layer.triangles;
  for (Eigen::Index t = 0; t < tris.cols(); ++t)
    for (int k = 0; k < 3; ++k) mesh->indices.push_back(static_cast<std::uint32_t>(tris(k, t)));
  mesh->material = material;
  render_internal::compute_vertex_normals(mesh);
}

}  // namespace

bool RenderOptions::is_valid(std::string* why) const {
  auto fail = [&](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  if (width < kMinSize || width > kMaxSize || height < kMinSize || height > kMaxSize)
    return fail("image size " + std::to_string(width) + "x" + std::to_string(height) + " must be within " +
                std::to_string(kMinSize) + ".." + std::to_string(kMaxSize) + " pixels per side");
  if (supersample < 1 || supersample > 4)
    return fail("supersample must be 1..4, got " + std::to_string(supersample));
  if (std::max(width, height) * supersample > kMaxSupersampledSize)
    return fail("image size " + std::to_string(width) + "x" + std::to_string(height) + " with supersample " +
                std::to_string(supersample) + " exceeds " + std::to_string(kMaxSupersampledSize) +
                " pixels per side; lower the supersampling");
  if (!in_unit_range(background)) return fail("background must be RGB in 0..1");
  if (lights.size() > kMaxLights) return fail("at most 8 lights, got " + std::to_string(lights.size()));
  for (std::size_t i = 0; i < lights.size(); ++i) {
    if (!lights[i].direction.allFinite() || lights[i].direction.norm() < 1e-9)
      return fail("light " + std::to_string(i) + ": direction must be a finite non-zero vector");
    if (!lights[i].colour.allFinite() || lights[i].colour.minCoeff() < 0)
      return fail("light " + std::to_string(i) + ": colour must be finite and non-negative");
  }
  if (!material_is_valid(skin, "skin material", why)) return false;
  if (!in_unit_range(wireframe_colour)) return fail("wireframe colour must be RGB in 0..1");
  return true;
}

RenderOptions default_render_options() {
  RenderOptions options;
  // all lights in the x = 0 plane: a symmetric face stays symmetric in the frontal view
  options.lights = {
      {Vec3(0.0, 0.55, 1.0), Vec3(0.80, 0.78, 0.74)},  // key: above the camera
      {Vec3(0.0, -0.45, 1.0), Vec3(0.18, 0.19, 0.22)}, // fill: from below, cooler
      {Vec3(0.0, 1.0, -0.2), Vec3(0.20, 0.20, 0.20)},  // top: lights the forehead and brows
  };
  return options;
}

struct Renderer::Impl {
  std::string name;
  std::unique_ptr<Backend> backend;
  RenderStats stats;
  // per-frame geometry, kept to reuse its capacity
  SolidMesh layer_mesh, back_cap, eyes, teeth, cavity;
  render_internal::BoundaryScratch boundary;
  Frame frame;

  TriangleBatch& next_batch() {
    if (frame.n_batches == frame.batches.size()) frame.batches.emplace_back();
    TriangleBatch& batch = frame.batches[frame.n_batches++];
    batch.clear();
    return batch;
  }
};

Renderer::Renderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Renderer::~Renderer() = default;

std::vector<std::string> Renderer::backend_names() { return {"osmesa", "null"}; }

std::unique_ptr<Renderer> Renderer::create(const std::string& backend, Status* status) {
  auto impl = std::make_unique<Impl>();
  impl->name = backend;
  Status created = Status::success();
  if (backend == "osmesa") {
    impl->backend = render_internal::make_osmesa_backend(&created);
  } else if (backend == "null") {
    impl->backend = std::make_unique<NullBackend>();
  } else {
    std::ostringstream message;
    message << "unknown render backend '" << backend << "'; valid backends:";
    for (const auto& name : backend_names()) message << ' ' << name;
    created = Status::error(message.str());
  }
  if (status) *status = created;
  if (!created || !impl->backend) return nullptr;
  return std::unique_ptr<Renderer>(new Renderer(std::move(impl)));
}

const std::string& Renderer::backend() const { return impl_->name; }
std::string Renderer::description() const { return impl_->backend->description(); }
const RenderStats& Renderer::stats() const { return impl_->stats; }

Status Renderer::render(const RenderScene& scene, const RenderOptions& options, Image* out) {
  if (!out) return Status::error("render: no output image given");
  std::string why;
  if (!options.is_valid(&why)) return Status::error("render options: " + why);
  if (!scene.camera.is_valid(&why)) return Status::error("render camera: " + why);
  if (!scene.decor.is_valid(&why)) return Status::error("render " + why);
  for (std::size_t i = 0; i < scene.surfaces.size(); ++i) {
    Status layer_status = check_layer(scene.surfaces[i], i);
    if (!layer_status) return layer_status;
  }
  for (std::size_t i = 0; i < scene.lines.size(); ++i) {
    const LineSet& lines = scene.lines[i];
    if (lines.from.cols() != lines.to.cols())
      return Status::error("line set " + std::to_string(i) + ": " + std::to_string(lines.from.cols()) +
                           " starts for " + std::to_string(lines.to.cols()) + " ends");
    if (!lines.from.allFinite() || !lines.to.allFinite())
      return Status::error("line set " + std::to_string(i) + ": points contain NaN or Inf");
    if (!(lines.width > 0) || !in_unit_range(lines.colour))
      return Status::error("line set " + std::to_string(i) + ": width must be positive and colour RGB 0..1");
  }

  Impl& im = *impl_;
  const Vec3 eye = scene.camera.eye();
  im.frame.n_batches = 0;
  im.frame.lines = &scene.lines;

  // skin layers: normals from the current positions, lit per vertex
  for (const SurfaceLayer& layer : scene.surfaces) {
    fill_layer_mesh(layer, layer.material ? *layer.material : options.skin, &im.layer_mesh);
    TriangleBatch& batch = im.next_batch();
    render_internal::light_mesh(im.layer_mesh, eye, options.lights, &batch);
    batch.wireframe = true;
    if (layer.close_back) {
      render_internal::build_back_cap(im.layer_mesh, &im.boundary, &im.back_cap);
      if (!im.back_cap.indices.empty()) {
        TriangleBatch& cap = im.next_batch();
        render_internal::light_mesh(im.back_cap, eye, options.lights, &cap);
        cap.wireframe = false;
      }
    }
  }
  // decor
  render_internal::build_decor_meshes(scene.decor, &im.eyes, &im.teeth, &im.cavity);
  for (const SolidMesh* mesh : {&im.cavity, &im.teeth, &im.eyes}) {
    if (mesh->indices.empty()) continue;
    TriangleBatch& batch = im.next_batch();
    render_internal::light_mesh(*mesh, eye, options.lights, &batch);
    batch.wireframe = false;
  }

  // depth range: the bounding sphere of everything drawn
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
  for (std::size_t b = 0; b < im.frame.n_batches; ++b) {
    const auto& xyz = im.frame.batches[b].xyz;
    for (std::size_t i = 0; i + 2 < xyz.size(); i += 3)
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min<double>(lo[k], xyz[i + k]);
        hi[k] = std::max<double>(hi[k], xyz[i + k]);
      }
  }
  for (const LineSet& lines : scene.lines)
    if (lines.from.cols() > 0) {
      lo = lo.cwiseMin(lines.from.rowwise().minCoeff()).cwiseMin(lines.to.rowwise().minCoeff());
      hi = hi.cwiseMax(lines.from.rowwise().maxCoeff()).cwiseMax(lines.to.rowwise().maxCoeff());
    }
  Real z_near = 0.1, z_far = 1000;
  if (lo.x() <= hi.x()) {
    const Vec3 centre = 0.5 * (lo + hi);
    const Real radius = std::max(0.5 * (hi - lo).norm(), 1e-6) * 1.05;
    const Real distance = (eye - centre).norm();
    z_far = distance + radius;
    z_near = std::max(distance - radius, 1e-3 * z_far);
  }
  im.frame.view = view_matrix(scene.camera);
  im.frame.projection =
      projection_matrix(scene.camera, Real(options.width) / Real(options.height), z_near, z_far);

  out->width = options.width;
  out->height = options.height;
  out->rgb.resize(static_cast<std::size_t>(options.width) * options.height * 3);
  Status drawn = im.backend->draw(im.frame, options, out);
  im.stats.framebuffer_allocations = im.backend->framebuffer_allocations();
  if (drawn) ++im.stats.frames;
  return drawn;
}

}  // namespace physface
