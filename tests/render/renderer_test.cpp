// Renderer tests on the open MediaPipe face and on synthetic spheres: coverage, symmetry,
// smooth (Gouraud) shading, determinism, eyes and teeth, and the validation errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "physface/mesh/tri_mesh.h"
#include "physface/render/renderer.h"

// Mesa's OSMesaCreateContextAttribs leaks about 200 bytes per context (libOSMesa 22.3.6, seen
// with LeakSanitizer even after OSMesaDestroyContext); keep sanitizer runs of this binary green.
// LeakSanitizer reads this hook when it is linked in; other builds never call it.
extern "C" const char* __lsan_default_suppressions() { return "leak:libOSMesa.so\n"; }

namespace physface {
namespace {

constexpr double kPi = 3.14159265358979323846;

// ---- fixtures: the open face mesh (simple OBJ reader) and spheres ----

struct Mesh {
  Matrix3X vertices;
  Matrix3Xi triangles;
};

std::string face_mesh_path() {
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("PHYSFACE_FACE_MESH")) candidates.push_back(env);
  const std::string name = "mediapipe_canonical_face_model_open.obj";
#ifdef PHYSFACE_ASSET_DIR
  candidates.push_back(std::string(PHYSFACE_ASSET_DIR) + "/faces/" + name);
#endif
#ifdef PHYSFACE_TEST_DATA
  candidates.push_back(std::string(PHYSFACE_TEST_DATA) + "/" + name);
#endif
  for (const auto& path : candidates)
    if (std::ifstream(path).good()) return path;
  std::string tried;
  for (const auto& path : candidates) tried += " " + path;
  ADD_FAILURE() << "face mesh not found; tried:" << tried << " (or set PHYSFACE_FACE_MESH)";
  return {};
}

// `v x y z` and `f a/ta b/tb c/tc` lines; vertex order is the file's (= MediaPipe landmark id)
Mesh read_obj(const std::string& path) {
  std::ifstream in(path);
  std::vector<Vec3> vs;
  std::vector<Eigen::Vector3i> fs;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::string tag;
    s >> tag;
    if (tag == "v") {
      Vec3 p;
      s >> p.x() >> p.y() >> p.z();
      vs.push_back(p);
    } else if (tag == "f") {
      Eigen::Vector3i t;
      for (int k = 0; k < 3; ++k) {
        std::string corner;
        s >> corner;
        t[k] = std::stoi(corner.substr(0, corner.find('/'))) - 1;
      }
      fs.push_back(t);
    }
  }
  Mesh mesh;
  mesh.vertices.resize(3, static_cast<Eigen::Index>(vs.size()));
  for (std::size_t i = 0; i < vs.size(); ++i) mesh.vertices.col(i) = vs[i];
  mesh.triangles.resize(3, static_cast<Eigen::Index>(fs.size()));
  for (std::size_t i = 0; i < fs.size(); ++i) mesh.triangles.col(i) = fs[i].cast<Index>();
  return mesh;
}

const Mesh& face() {
  static const Mesh mesh = read_obj(face_mesh_path());
  return mesh;
}

// UV sphere, counter-clockwise seen from outside; `flat` gives every triangle its own three
// vertices, so the area-weighted vertex normals become facet normals (flat shading)
Mesh sphere(int segments, int rings, bool flat) {
  std::vector<Vec3> grid;
  for (int r = 0; r <= rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const double theta = kPi * r / rings, phi = 2 * kPi * s / segments;
      grid.emplace_back(std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi));
    }
  std::vector<Eigen::Vector3i> tris;
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const int a = r * segments + s, b = r * segments + (s + 1) % segments;
      const int c = a + segments, d = b + segments;
      if (r > 0) tris.emplace_back(a, b, c);
      if (r + 1 < rings) tris.emplace_back(b, d, c);
    }
  Mesh mesh;
  if (!flat) {
    mesh.vertices.resize(3, static_cast<Eigen::Index>(grid.size()));
    for (std::size_t i = 0; i < grid.size(); ++i) mesh.vertices.col(i) = grid[i];
    mesh.triangles.resize(3, static_cast<Eigen::Index>(tris.size()));
    for (std::size_t i = 0; i < tris.size(); ++i) mesh.triangles.col(i) = tris[i].cast<Index>();
  } else {
    mesh.vertices.resize(3, static_cast<Eigen::Index>(3 * tris.size()));
    mesh.triangles.resize(3, static_cast<Eigen::Index>(tris.size()));
    for (std::size_t i = 0; i < tris.size(); ++i)
      for (int k = 0; k < 3; ++k) {
        mesh.vertices.col(3 * i + k) = grid[tris[i][k]];
        mesh.triangles(k, i) = static_cast<Index>(3 * i + k);
      }
  }
  return mesh;
}

// ---- helpers ----

Renderer& osmesa() {
  static std::unique_ptr<Renderer> renderer = [] {
    Status status;
    auto r = Renderer::create("osmesa", &status);
    EXPECT_TRUE(status.ok) << status.message;
    return r;
  }();
  return *renderer;
}

RenderScene face_scene(const std::string& view, bool decor) {
  RenderScene scene;
  SurfaceLayer skin;
  skin.positions = &face().vertices;
  skin.triangles = &face().triangles;
  skin.close_back = true;
  scene.surfaces.push_back(skin);
  if (decor) {
    Status status;
    scene.decor = make_face_decor(face().vertices, mediapipe_face_feature_ids(), &status);
    EXPECT_TRUE(status.ok) << status.message;
  }
  Vec3 centre;
  Real size;
  bounding_centre_and_size(face().vertices, &centre, &size);
  Status status;
  scene.camera = camera_preset(view, centre, size, &status);
  EXPECT_TRUE(status.ok) << status.message;
  return scene;
}

RenderOptions options(int size) {
  RenderOptions o = default_render_options();
  o.width = o.height = size;
  return o;
}

Image render_ok(const RenderScene& scene, const RenderOptions& o) {
  Image image;
  const Status status = osmesa().render(scene, o, &image);
  EXPECT_TRUE(status.ok) << status.message;
  return image;
}

double background_distance(const Image& image, int x, int y, const Vec3& background) {
  const std::uint8_t* p = image.pixel(x, y);
  double d = 0;
  for (int k = 0; k < 3; ++k) d = std::max(d, std::abs(p[k] - background[k] * 255.0));
  return d;
}

double covered_fraction(const Image& image, const Vec3& background) {
  int covered = 0;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) covered += background_distance(image, x, y, background) > 3;
  return covered / static_cast<double>(image.width * image.height);
}

double luminance(const std::uint8_t* p) { return 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2]; }

cv::Point to_point(const Eigen::Vector2d& p) {
  return {static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y()))};
}

std::vector<cv::Point> project_ring(const Camera& camera, int size, const std::vector<Index>& ids) {
  std::vector<cv::Point> ring;
  for (Index id : ids) ring.push_back(to_point(project_to_pixel(camera, size, size, face().vertices.col(id))));
  return ring;
}

// ---- backend selection and validation ----

TEST(Renderer, UnknownBackendListsValidNames) {
  Status status;
  auto renderer = Renderer::create("vulkan", &status);
  EXPECT_EQ(renderer, nullptr);
  EXPECT_FALSE(status.ok);
  EXPECT_NE(status.message.find("vulkan"), std::string::npos) << status.message;
  EXPECT_NE(status.message.find("osmesa"), std::string::npos) << status.message;
  EXPECT_NE(status.message.find("null"), std::string::npos) << status.message;
}

TEST(Renderer, NullBackendReturnsBackgroundImage) {
  Status status;
  auto renderer = Renderer::create("null", &status);
  ASSERT_NE(renderer, nullptr) << status.message;
  RenderOptions o = options(64);
  o.background = Vec3(1.0, 0.5, 0.0);
  Image image;
  ASSERT_TRUE(renderer->render(face_scene("frontal", true), o, &image).ok);
  ASSERT_EQ(image.width, 64);
  ASSERT_EQ(image.height, 64);
  ASSERT_TRUE(image.is_consistent());
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      EXPECT_EQ(image.pixel(x, y)[0], 255);
      EXPECT_EQ(image.pixel(x, y)[1], 128);
      EXPECT_EQ(image.pixel(x, y)[2], 0);
    }
}

TEST(RenderOptions, DefaultsAreValidAndLightsLieInTheMidPlane) {
  const RenderOptions o = default_render_options();
  std::string why;
  EXPECT_TRUE(o.is_valid(&why)) << why;
  EXPECT_FALSE(o.lights.empty());
  for (const Light& light : o.lights) EXPECT_EQ(light.direction.x(), 0.0);
}

TEST(RenderOptions, RejectsBadSizeSupersampleAndColours) {
  auto reason = [](RenderOptions o) {
    std::string why;
    EXPECT_FALSE(o.is_valid(&why));
    return why;
  };
  RenderOptions o = default_render_options();
  o.width = 8;
  EXPECT_NE(reason(o).find("16..4096"), std::string::npos);
  o = default_render_options();
  o.height = 5000;
  EXPECT_NE(reason(o).find("16..4096"), std::string::npos);
  o = default_render_options();
  o.supersample = 0;
  EXPECT_NE(reason(o).find("supersample"), std::string::npos);
  o.supersample = 5;
  EXPECT_NE(reason(o).find("supersample"), std::string::npos);
  o = default_render_options();
  o.width = 4096;
  o.supersample = 4;
  EXPECT_NE(reason(o).find("8192"), std::string::npos);
  o = default_render_options();
  o.background = Vec3(2, 0, 0);
  EXPECT_NE(reason(o).find("background"), std::string::npos);
  o = default_render_options();
  o.lights.resize(9);
  EXPECT_NE(reason(o).find("8 lights"), std::string::npos);
  o = default_render_options();
  o.lights[0].direction = Vec3::Zero();
  EXPECT_NE(reason(o).find("light 0"), std::string::npos);
}

TEST(Renderer, RenderReportsInvalidOptionsAndScenes) {
  Image image;
  RenderOptions o = options(64);
  o.supersample = 9;
  Status status = osmesa().render(face_scene("frontal", false), o, &image);
  EXPECT_FALSE(status.ok);
  EXPECT_NE(status.message.find("supersample"), std::string::npos) << status.message;

  Matrix3Xi bad = face().triangles;
  bad(1, 7) = 468;
  RenderScene scene = face_scene("frontal", false);
  scene.surfaces[0].triangles = &bad;
  status = osmesa().render(scene, options(64), &image);
  EXPECT_FALSE(status.ok);
  EXPECT_NE(status.message.find("triangle 7"), std::string::npos) << status.message;
  EXPECT_NE(status.message.find("468"), std::string::npos) << status.message;

  scene = face_scene("frontal", false);
  scene.surfaces[0].positions = nullptr;
  EXPECT_FALSE(osmesa().render(scene, options(64), &image).ok);

  scene = face_scene("frontal", false);
  Matrix3X colours = Matrix3X::Ones(3, 10);
  scene.surfaces[0].vertex_colours = &colours;
  status = osmesa().render(scene, options(64), &image);
  EXPECT_FALSE(status.ok);
  EXPECT_NE(status.message.find("10 vertex colours"), std::string::npos) << status.message;

  scene = face_scene("frontal", false);
  scene.camera.elevation_deg = 95;
  EXPECT_FALSE(osmesa().render(scene, options(64), &image).ok);

  scene = face_scene("frontal", true);
  scene.decor.eye_radius = -1;
  status = osmesa().render(scene, options(64), &image);
  EXPECT_FALSE(status.ok);
  EXPECT_NE(status.message.find("eye_radius"), std::string::npos) << status.message;
}

// ---- the face ----

TEST(FaceRender, FaceCoversASensibleShareOfTheFrame) {
  for (const char* view : {"frontal", "oblique"}) {
    const RenderOptions o = options(256);
    const Image image = render_ok(face_scene(view, true), o);
    const double covered = covered_fraction(image, o.background);
    EXPECT_GT(covered, 0.20) << view;
    EXPECT_LT(covered, 0.80) << view;
    // the face is not clipped: the border rows and columns show only background
    for (int i = 0; i < 256; ++i) {
      EXPECT_LE(background_distance(image, i, 0, o.background), 3) << view;
      EXPECT_LE(background_distance(image, i, 255, o.background), 3) << view;
      EXPECT_LE(background_distance(image, 0, i, o.background), 3) << view;
      EXPECT_LE(background_distance(image, 255, i, o.background), 3) << view;
    }
  }
}

// The rest face is exactly symmetric about x = 0 and the default lights lie in that plane, so
// the frontal image must equal its mirror image up to rasterisation differences along edges:
// mean absolute difference below 0.25 grey levels and at most 0.1 % of pixels off by more than
// 24 (llvmpipe measured 0.001 and 0 here).
TEST(FaceRender, FrontalRestFaceIsMirrorSymmetric) {
  const Image image = render_ok(face_scene("frontal", true), options(256));
  double sum = 0;
  int large = 0;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      const std::uint8_t* a = image.pixel(x, y);
      const std::uint8_t* b = image.pixel(image.width - 1 - x, y);
      int worst = 0;
      for (int k = 0; k < 3; ++k) {
        sum += std::abs(a[k] - b[k]);
        worst = std::max(worst, std::abs(a[k] - b[k]));
      }
      large += worst > 24;
    }
  const double n = image.width * image.height;
  EXPECT_LT(sum / (3 * n), 0.25);
  EXPECT_LE(large / n, 0.001);
}

TEST(FaceRender, SameStillTwiceGivesIdenticalBytesWithoutReallocating) {
  const RenderScene scene = face_scene("oblique", true);
  const RenderOptions o = options(200);
  const Image first = render_ok(scene, o);
  const int allocations = osmesa().stats().framebuffer_allocations;
  const auto frames = osmesa().stats().frames;
  const Image second = render_ok(scene, o);
  EXPECT_EQ(first.rgb, second.rgb);
  EXPECT_EQ(osmesa().stats().framebuffer_allocations, allocations);
  EXPECT_EQ(osmesa().stats().frames, frames + 1);
}

TEST(FaceRender, EyeWhitesAndIrisesShowInsideTheEyeOpenings) {
  const int size = 384;
  const auto ids = mediapipe_face_feature_ids();
  for (const bool decor : {true, false}) {
    const RenderScene scene = face_scene("frontal", decor);
    const Image image = render_ok(scene, options(size));
    for (const auto* ring : {&ids.right_eye_ring, &ids.left_eye_ring}) {
      cv::Mat opening(size, size, CV_8U, cv::Scalar(0));
      cv::fillPoly(opening, std::vector<std::vector<cv::Point>>{project_ring(scene.camera, size, *ring)},
                   cv::Scalar(255));
      cv::erode(opening, opening, cv::Mat(), cv::Point(-1, -1), 1);  // stay off the lid edge
      int white = 0, dark = 0, inside = 0;
      for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
          if (!opening.at<std::uint8_t>(y, x)) continue;
          ++inside;
          const std::uint8_t* p = image.pixel(x, y);
          const int spread = std::max({p[0], p[1], p[2]}) - std::min({p[0], p[1], p[2]});
          white += p[0] > 170 && p[1] > 170 && p[2] > 160 && spread < 40;
          // pupil: neutral near-black; iris: brown (red > green > blue, well saturated)
          const bool pupil = luminance(p) < 25 && spread < 15;
          const bool iris = p[0] > p[1] && p[1] > p[2] && p[0] - p[2] > 50 && p[0] > 60 && p[0] < 200;
          dark += pupil || iris;
        }
      ASSERT_GT(inside, 50);
      if (decor) {
        EXPECT_GT(white, inside / 10) << "eye white pixels in the opening";
        EXPECT_GT(dark, inside / 5) << "iris/pupil pixels in the opening";
      } else {
        EXPECT_EQ(white, 0);
        EXPECT_LT(dark, inside / 20);  // the socket behind is dark red, neither iris nor pupil
      }
    }
  }
}

TEST(FaceRender, RelaxedLipsShowASliverOfTeethOverADarkCavity) {
  // the relaxed mesh's lips are parted by 5.5 mm: the upper incisors show just under the upper lip
  // (a third of the gap, as a relaxed face shows 1-2 mm of them) and the rest of the gap is the dark
  // cavity, not a wall of teeth; without teeth the whole gap is the cavity
  const int size = 384;
  for (const bool teeth : {true, false}) {
    RenderScene scene = face_scene("frontal", true);
    scene.decor.teeth = teeth;
    const Image image = render_ok(scene, options(size));
    const Vec3 upper = face().vertices.col(13), lower = face().vertices.col(14);
    for (Real dx : {-0.3, 0.0, 0.3}) {  // cm either side of the midline
      const Vec3 side(dx, 0, 0);
      // scan down the gap's upper half for the teeth's edge
      double brightest = 0;
      for (Real t = 0.05; t <= 0.5; t += 0.05) {
        const cv::Point c = to_point(project_to_pixel(scene.camera, size, size, (1 - t) * upper + t * lower + side));
        brightest = std::max(brightest, luminance(image.pixel(c.x, c.y)));
      }
      const cv::Point mid = to_point(project_to_pixel(scene.camera, size, size, 0.4 * upper + 0.6 * lower + side));
      const std::uint8_t* p = image.pixel(mid.x, mid.y);
      if (teeth) EXPECT_GT(brightest, 150) << "a sliver of teeth at dx " << dx;
      else EXPECT_LT(brightest, 60) << "cavity at dx " << dx;
      EXPECT_LT(luminance(p), 60) << "the middle of the gap is the cavity, dx " << dx;
      EXPECT_GE(p[0], p[2]) << "cavity is reddish, not background";
    }
  }
}

// Eyeballs, teeth and cavity must stay behind the skin: adding them may only change pixels in the
// eye and mouth openings (projected contours, dilated 3 px for anti-aliased edges).
TEST(FaceRender, DecorShowsOnlyThroughTheOpenings) {
  const int size = 384;
  const auto ids = mediapipe_face_feature_ids();
  for (const char* view : {"frontal", "oblique"}) {
    const RenderScene with = face_scene(view, true), without = face_scene(view, false);
    const Image a = render_ok(with, options(size)), b = render_ok(without, options(size));
    std::vector<Index> mouth = ids.upper_inner_lip;  // the lip opening as one closed polygon
    mouth.insert(mouth.end(), ids.lower_inner_lip.rbegin(), ids.lower_inner_lip.rend());
    cv::Mat openings(size, size, CV_8U, cv::Scalar(0));
    for (const std::vector<Index>* ring : {&ids.right_eye_ring, &ids.left_eye_ring,
                                           static_cast<const std::vector<Index>*>(&mouth)})
      cv::fillPoly(openings, std::vector<std::vector<cv::Point>>{project_ring(with.camera, size, *ring)},
                   cv::Scalar(255));
    cv::dilate(openings, openings, cv::Mat(), cv::Point(-1, -1), 3);
    int outside = 0, changed = 0;
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x) {
        int diff = 0;
        for (int k = 0; k < 3; ++k) diff = std::max(diff, std::abs(a.pixel(x, y)[k] - b.pixel(x, y)[k]));
        if (diff <= 8) continue;
        ++changed;
        outside += !openings.at<std::uint8_t>(y, x);
      }
    EXPECT_GT(changed, 100) << view;
    EXPECT_EQ(outside, 0) << view;
  }
}

TEST(FaceRender, VertexColoursReplaceTheSkinColour) {
  RenderScene scene = face_scene("frontal", false);
  const Matrix3X green = Vec3(0.1, 0.9, 0.1).replicate(1, face().vertices.cols());
  scene.surfaces[0].vertex_colours = &green;
  const Image image = render_ok(scene, options(128));
  const std::uint8_t* p = image.pixel(64, 50);  // forehead
  EXPECT_GT(p[1], 2 * p[0]);
  EXPECT_GT(p[1], 2 * p[2]);
}

TEST(FaceRender, LowerTeethTurnDownWithTheJaw) {
  // decor alone (no skin), frontal: the lowest tooth pixel moves down as the jaw opens
  auto lowest_bright_row = [](double jaw_deg) {
    RenderScene scene = face_scene("frontal", true);
    scene.surfaces.clear();
    scene.decor.eyes = false;
    scene.decor.mouth_cavity = false;
    scene.decor.jaw_angle_deg = jaw_deg;
    const Image image = render_ok(scene, options(256));
    int lowest = -1;
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x)
        if (luminance(image.pixel(x, y)) > 100) lowest = y;
    return lowest;
  };
  const int closed = lowest_bright_row(0), open = lowest_bright_row(15);
  ASSERT_GT(closed, 0);
  EXPECT_GT(open, closed + 5);
}

TEST(FaceRender, LinesAndWireframeDraw) {
  const int size = 128;
  RenderScene scene = face_scene("frontal", false);
  const Image plain = render_ok(scene, options(size));
  RenderOptions wire = options(size);
  wire.wireframe_overlay = true;
  wire.wireframe_colour = Vec3(0, 0, 1);
  const Image wired = render_ok(scene, wire);
  int blue = 0;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) blue += wired.pixel(x, y)[2] > plain.pixel(x, y)[2] + 40;
  EXPECT_GT(blue, size * size / 50);

  // a muscle-like segment inside the face: hidden by the skin unless drawn on top
  LineSet muscle;
  muscle.from = Vec3(-3, -2, 2).replicate(1, 1);
  muscle.to = Vec3(3, -2, 2).replicate(1, 1);
  muscle.colour = Vec3(0, 1, 0);
  muscle.width = 3;
  scene.lines = {muscle};
  const Image hidden = render_ok(scene, options(size));
  scene.lines[0].on_top = true;
  const Image shown = render_ok(scene, options(size));
  const cv::Point mid = to_point(project_to_pixel(scene.camera, size, size, Vec3(0, -2, 2)));
  EXPECT_EQ(std::vector<std::uint8_t>(hidden.pixel(mid.x, mid.y), hidden.pixel(mid.x, mid.y) + 3),
            std::vector<std::uint8_t>(plain.pixel(mid.x, mid.y), plain.pixel(mid.x, mid.y) + 3));
  EXPECT_GT(shown.pixel(mid.x, mid.y)[1], 200);
  EXPECT_LT(shown.pixel(mid.x, mid.y)[0], 60);
}

// ---- decor fitting ----

TEST(FaceDecorFit, EyesAndTeethSitBehindTheOpeningsSymmetrically) {
  Status status;
  const FaceDecor decor = make_face_decor(face().vertices, mediapipe_face_feature_ids(), &status);
  ASSERT_TRUE(status.ok) << status.message;
  ASSERT_TRUE(decor.eyes && decor.teeth && decor.mouth_cavity);
  EXPECT_NEAR(decor.eye_centre[0].x(), -decor.eye_centre[1].x(), 1e-9);
  EXPECT_NEAR(decor.eye_centre[0].y(), decor.eye_centre[1].y(), 1e-9);
  EXPECT_LT(decor.eye_centre[0].x(), 0);  // [0] is the subject's right, at -x
  // the canonical eye is about 2.6 cm wide: radius a bit over half of it
  EXPECT_GT(decor.eye_radius, 1.3);
  EXPECT_LT(decor.eye_radius, 1.7);
  // no surface vertex inside an eyeball
  for (const Vec3& centre : decor.eye_centre)
    EXPECT_GT((face().vertices.colwise() - centre).colwise().norm().minCoeff(), decor.eye_radius);
  // teeth: ordered -x to +x, behind the inner lip midpoints
  ASSERT_GE(decor.upper_teeth_arc.size(), 3u);
  EXPECT_LT(decor.upper_teeth_arc.front().x(), decor.upper_teeth_arc.back().x());
  const std::size_t mid = decor.upper_teeth_arc.size() / 2;
  EXPECT_LT(decor.upper_teeth_arc[mid].z(), face().vertices(2, 13));
  EXPECT_LT(decor.lower_teeth_arc[mid].z(), decor.upper_teeth_arc[mid].z());
  EXPECT_GT(decor.tooth_height, 0.5);
  EXPECT_LT(decor.cavity_centre.z(), face().vertices(2, 78));
}

TEST(FaceDecorFit, SkinMarkingsAreMirrorSymmetric) {
  // the brow band once painted a lopsided brow: contour vertices on the band's polygon fell inside
  // it on one side only, by rounding
  const Matrix3X& v = face().vertices;
  const Matrix3X c = skin_marking_colours(v, mediapipe_skin_marking_ids(), Vec3(0.85, 0.64, 0.52));
  int pairs = 0;
  for (Index a = 0; a < v.cols(); ++a) {
    const Vec3 mirror(-v(0, a), v(1, a), v(2, a));
    Index b = 0;
    (v.colwise() - mirror).colwise().squaredNorm().minCoeff(&b);
    if ((v.col(b) - mirror).norm() > 1e-3) continue;
    ++pairs;
    EXPECT_LT((c.col(a) - c.col(b)).norm(), 1e-9) << "vertex " << a << " and its mirror " << b;
  }
  EXPECT_GT(pairs, 400);
}

TEST(FaceDecorFit, ARefinedFaceCarriesTheCoarseMarkingsNotAStaircase) {
  // at refine 1 the band tests at the new vertices drew ragged brows and lip edges; the refined
  // vertices now take the mean of their two parents, the coarse face's Gouraud blend
  TriMesh coarse;
  coarse.vertices = face().vertices;
  coarse.triangles = face().triangles;
  const TriMesh fine = subdivide_midpoint(coarse);
  const Vec3 skin(0.85, 0.64, 0.52);
  const Matrix3X c0 = skin_marking_colours(coarse.vertices, mediapipe_skin_marking_ids(), skin);
  const Matrix3X c1 = skin_marking_colours(fine, mediapipe_skin_marking_ids(), skin);
  ASSERT_EQ(c1.cols(), fine.n_vertices());
  EXPECT_EQ(c1.leftCols(coarse.n_vertices()), c0);
  int blended = 0;
  for (Index v = coarse.n_vertices(); v < fine.n_vertices(); ++v) {
    const auto& p = fine.midpoint_of[static_cast<std::size_t>(v)];
    EXPECT_LT((c1.col(v) - 0.5 * (c0.col(p[0]) + c0.col(p[1]))).norm(), 1e-12) << v;
    blended += (c0.col(p[0]) - c0.col(p[1])).norm() > 0.05;
  }
  EXPECT_GT(blended, 100);  // edges across the brows, lips and lids
}

TEST(FaceDecorFit, PartsForExportAreTheRenderersMeshesWithTheLowerRowOnTheJaw) {
  Status status;
  FaceDecor decor = make_face_decor(face().vertices, mediapipe_face_feature_ids(), &status);
  ASSERT_TRUE(status.ok) << status.message;
  decor.jaw_angle_deg = 10;  // the parts are always at angle 0
  const std::vector<DecorPart> parts = decor_parts(decor);
  ASSERT_EQ(parts.size(), 4u);
  const char* names[] = {"eyes", "upper_teeth", "lower_teeth", "mouth_cavity"};
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const DecorPart& p = parts[k];
    EXPECT_EQ(p.name, names[k]);
    EXPECT_EQ(p.on_jaw, p.name == "lower_teeth");
    ASSERT_GT(p.positions.cols(), 0);
    EXPECT_EQ(p.normals.cols(), p.positions.cols());
    EXPECT_EQ(p.colours.cols(), p.positions.cols());
    EXPECT_LT((p.normals.colwise().norm().array() - 1).abs().maxCoeff(), 1e-6);
    EXPECT_GE(p.triangles.minCoeff(), 0);
    EXPECT_LT(p.triangles.maxCoeff(), p.positions.cols());
  }
  // the eyes are two balls of the fitted radius about the fitted centres
  const Matrix3X& eyes = parts[0].positions;
  const Index half = eyes.cols() / 2;
  EXPECT_NEAR((eyes.leftCols(half).colwise() - decor.eye_centre[0]).colwise().norm().maxCoeff(), decor.eye_radius, 1e-5);
  EXPECT_NEAR((eyes.rightCols(half).colwise() - decor.eye_centre[1]).colwise().norm().maxCoeff(), decor.eye_radius, 1e-5);
  // the lower row at rest: its biting edge on the lower arc, below the upper row's
  EXPECT_LT(parts[2].positions.row(1).minCoeff(), parts[1].positions.row(1).minCoeff());
  EXPECT_NEAR(parts[2].positions.row(1).maxCoeff(),
              std::max_element(decor.lower_teeth_arc.begin(), decor.lower_teeth_arc.end(),
                               [](const Vec3& a, const Vec3& b) { return a.y() < b.y(); })->y(), 1e-5);
}

TEST(FaceDecorFit, RejectsOutOfRangeIds) {
  FaceFeatureIds ids = mediapipe_face_feature_ids();
  ids.left_eye_ring[3] = 999;
  Status status;
  const FaceDecor decor = make_face_decor(face().vertices, ids, &status);
  EXPECT_FALSE(status.ok);
  EXPECT_NE(status.message.find("left_eye_ring"), std::string::npos) << status.message;
  EXPECT_NE(status.message.find("999"), std::string::npos) << status.message;
  EXPECT_FALSE(decor.eyes || decor.teeth || decor.mouth_cavity);
}

// ---- the sphere ----

RenderScene sphere_scene(const Mesh& mesh) {
  RenderScene scene;
  SurfaceLayer layer;
  layer.positions = &mesh.vertices;
  layer.triangles = &mesh.triangles;
  scene.surfaces.push_back(layer);
  Status status;
  scene.camera = camera_preset("frontal", Vec3::Zero(), 2.0, &status);
  return scene;
}

RenderOptions sphere_options() {
  RenderOptions o = options(256);
  o.lights = {{Vec3(0.6, 0.4, 1.0), Vec3(0.9, 0.9, 0.9)}};
  o.skin.specular = Vec3::Zero();
  return o;
}

TEST(SphereRender, CoversTheFrameSensibly) {
  const Mesh mesh = sphere(48, 24, false);
  const Image image = render_ok(sphere_scene(mesh), sphere_options());
  const double covered = covered_fraction(image, sphere_options().background);
  EXPECT_GT(covered, 0.20);
  EXPECT_LT(covered, 0.80);
}

// Gouraud shading interpolates vertex colours, so intensity along a scanline is smooth: its
// second differences stay within quantisation noise (<= 3 levels of the green channel) away
// from the silhouette. Flat shading steps by several levels at every facet edge; the same
// measure on a flat-shaded copy of the sphere must exceed 6.
TEST(SphereRender, GouraudShadingHasNoFacetSteps) {
  auto max_second_difference = [](const Mesh& mesh) {
    const Image image = render_ok(sphere_scene(mesh), sphere_options());
    const int y = image.height * 2 / 5;  // off the equator, where rows of facets run diagonally
    std::vector<int> xs;
    for (int x = 0; x < image.width; ++x)
      if (background_distance(image, x, y, sphere_options().background) > 3) xs.push_back(x);
    EXPECT_GT(xs.size(), 60u);
    const int x0 = xs.front(), x1 = xs.back();
    const int margin = (x1 - x0) / 6;  // stay clear of the silhouette
    int worst = 0;
    for (int x = x0 + margin; x <= x1 - margin; ++x) {
      const int d2 = image.pixel(x - 1, y)[1] - 2 * image.pixel(x, y)[1] + image.pixel(x + 1, y)[1];
      worst = std::max(worst, std::abs(d2));
    }
    return worst;
  };
  EXPECT_LE(max_second_difference(sphere(48, 24, false)), 3);
  EXPECT_GT(max_second_difference(sphere(48, 24, true)), 6);
}

}  // namespace
}  // namespace physface
