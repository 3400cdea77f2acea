// Gouraud shading on the CPU: normals from the current (deformed) positions every frame, then
// Blinn-Phong per vertex; GL only interpolates the resulting colours across each triangle.
// Doing the lighting here keeps it independent of the GL's fixed-function path and lets
// vertex colours (strain maps) and the inner side's colour use the same code.
#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/Geometry>

#include "render_internal.h"

namespace physface::render_internal {

void compute_vertex_normals(SolidMesh* mesh) {
  mesh->normals.assign(mesh->positions.size(), Vec3f::Zero());
  const auto& p = mesh->positions;
  for (std::size_t t = 0; t + 2 < mesh->indices.size(); t += 3) {
    const std::uint32_t a = mesh->indices[t], b = mesh->indices[t + 1], c = mesh->indices[t + 2];
    // the unnormalised cross product is twice the area times the unit normal: area weighting
    const Vec3f n = (p[b] - p[a]).cross(p[c] - p[a]);
    mesh->normals[a] += n;
    mesh->normals[b] += n;
    mesh->normals[c] += n;
  }
  for (auto& n : mesh->normals) {
    const float len = n.norm();
    n = len > 0 ? Vec3f(n / len) : Vec3f::UnitZ();
  }
}

void build_back_cap(const SolidMesh& surface, BoundaryScratch* scratch, SolidMesh* cap) {
  cap->clear();
  cap->unlit = true;
  const std::size_t n = surface.positions.size();
  // boundary edges: directed edges whose undirected edge belongs to one triangle only
  auto& edges = scratch->edges;
  edges.clear();
  for (std::size_t t = 0; t + 2 < surface.indices.size(); t += 3)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = surface.indices[t + k], b = surface.indices[t + (k + 1) % 3];
      edges.push_back({std::min(a, b), std::max(a, b), a});
    }
  std::sort(edges.begin(), edges.end());
  scratch->next.assign(n, -1);
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i + 1;
    while (j < edges.size() && edges[j][0] == edges[i][0] && edges[j][1] == edges[i][1]) ++j;
    if (j == i + 1) {
      const std::uint32_t tail = edges[i][2], head = tail == edges[i][0] ? edges[i][1] : edges[i][0];
      scratch->next[tail] = head;
    }
    i = j;
  }
  // walk the loops, keep the longest by perimeter
  scratch->visited.assign(n, 0);
  scratch->best.clear();
  float best_length = 0;
  for (std::size_t start = 0; start < n; ++start) {
    if (scratch->next[start] < 0 || scratch->visited[start]) continue;
    scratch->loop.clear();
    float length = 0;
    std::int64_t v = static_cast<std::int64_t>(start);
    while (v >= 0 && !scratch->visited[v]) {
      scratch->visited[v] = 1;
      scratch->loop.push_back(static_cast<std::uint32_t>(v));
      const std::int64_t w = scratch->next[v];
      if (w >= 0) length += (surface.positions[w] - surface.positions[v]).norm();
      v = w;
    }
    if (v == static_cast<std::int64_t>(start) && scratch->loop.size() >= 3 && length > best_length) {
      best_length = length;
      std::swap(scratch->best, scratch->loop);
    }
  }
  if (scratch->best.empty()) return;

  // apex: behind the loop's centroid, against the surface's mean normal, three quarters of the
  // way to the loop's deepest point, so the cone stays inside the mask
  Vec3f centroid = Vec3f::Zero(), mean_normal = Vec3f::Zero();
  for (std::uint32_t v : scratch->best) centroid += surface.positions[v];
  centroid /= static_cast<float>(scratch->best.size());
  for (const auto& normal : surface.normals) mean_normal += normal;
  if (mean_normal.norm() == 0) return;
  mean_normal.normalize();
  float depth = 0;
  for (std::uint32_t v : scratch->best) depth = std::max(depth, (centroid - surface.positions[v]).dot(mean_normal));
  const Vec3f apex = centroid - 0.75f * depth * mean_normal;

  const Vec3f colour = (0.4 * surface.material.back_diffuse).cast<float>();
  cap->positions.push_back(apex);
  for (std::uint32_t v : scratch->best) cap->positions.push_back(surface.positions[v]);
  cap->normals.assign(cap->positions.size(), mean_normal);
  cap->colours.assign(cap->positions.size(), colour);
  const auto m = static_cast<std::uint32_t>(scratch->best.size());
  for (std::uint32_t i = 0; i < m; ++i) cap->indices.insert(cap->indices.end(), {0u, 1 + (i + 1) % m, 1 + i});
}

void light_mesh(const SolidMesh& mesh, const Vec3& eye, const std::vector<Light>& lights,
                TriangleBatch* out) {
  struct LightF {
    Vec3f direction, colour;
  };
  std::array<LightF, 8> light_f;
  const std::size_t n_lights = std::min<std::size_t>(lights.size(), light_f.size());
  for (std::size_t i = 0; i < n_lights; ++i) {
    const Vec3 d = lights[i].direction.normalized();
    light_f[i] = {d.cast<float>(), lights[i].colour.cast<float>()};
  }
  const Material& m = mesh.material;
  const Vec3f ambient = m.ambient.cast<float>();
  const Vec3f specular = m.specular.cast<float>();
  const Vec3f back_base = m.back_diffuse.cast<float>();
  const float shininess = static_cast<float>(m.shininess);
  const Vec3f eye_f = eye.cast<float>();
  const bool has_specular = specular.maxCoeff() > 0;

  const std::size_t n = mesh.positions.size();
  out->xyz.resize(3 * n);
  out->front_rgb.resize(3 * n);
  out->back_rgb.resize(3 * n);
  out->indices.assign(mesh.indices.begin(), mesh.indices.end());
  if (mesh.unlit) {
    for (std::size_t v = 0; v < n; ++v)
      for (int k = 0; k < 3; ++k) {
        out->xyz[3 * v + k] = mesh.positions[v][k];
        out->front_rgb[3 * v + k] = out->back_rgb[3 * v + k] = std::clamp(mesh.colours[v][k], 0.0f, 1.0f);
      }
    return;
  }
  for (std::size_t v = 0; v < n; ++v) {
    const Vec3f& p = mesh.positions[v];
    const Vec3f& normal = mesh.normals[v];
    const Vec3f& base = mesh.colours[v];
    Vec3f to_eye = eye_f - p;
    const float eye_len = to_eye.norm();
    if (eye_len > 0) to_eye /= eye_len;

    // front side: outward normal; back side: the inward normal, no highlight
    Vec3f diffuse_front = ambient, diffuse_back = ambient, highlight = Vec3f::Zero();
    for (std::size_t i = 0; i < n_lights; ++i) {
      const float ndl = normal.dot(light_f[i].direction);
      if (ndl > 0) {
        diffuse_front += ndl * light_f[i].colour;
        if (has_specular) {
          const Vec3f half = (light_f[i].direction + to_eye).normalized();
          const float ndh = std::max(0.0f, normal.dot(half));
          highlight += std::pow(ndh, shininess) * light_f[i].colour;
        }
      } else {
        diffuse_back -= ndl * light_f[i].colour;
      }
    }
    const Vec3f front = base.cwiseProduct(diffuse_front) + specular.cwiseProduct(highlight);
    const Vec3f back = back_base.cwiseProduct(diffuse_back);
    for (int k = 0; k < 3; ++k) {
      out->xyz[3 * v + k] = p[k];
      out->front_rgb[3 * v + k] = std::clamp(front[k], 0.0f, 1.0f);
      out->back_rgb[3 * v + k] = std::clamp(back[k], 0.0f, 1.0f);
    }
  }
}

}  // namespace physface::render_internal
