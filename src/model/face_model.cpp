#include "physface/model/face_model.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "physface/sim/forces.h"

namespace physface {

const char* node_layer_name(NodeLayer layer) {
  switch (layer) {
    case NodeLayer::epidermis: return "epidermis";
    case NodeLayer::dermis: return "dermis";
    case NodeLayer::fascia: return "fascia";
    case NodeLayer::bone: return "bone";
    case NodeLayer::lattice: return "lattice";
  }
  return "?";
}

const char* spring_layer_name(SpringLayer layer) {
  switch (layer) {
    case SpringLayer::epidermis: return "epidermis";
    case SpringLayer::dermis: return "dermis";
    case SpringLayer::subcutaneous: return "subcutaneous";
    case SpringLayer::muscle: return "muscle";
    case SpringLayer::lattice: return "lattice";
  }
  return "?";
}

Real FaceModel::size() const {
  if (n_nodes == 0) return 1.0;
  const Vec3 lo = node_rest.rowwise().minCoeff(), hi = node_rest.rowwise().maxCoeff();
  return std::max<Real>((hi - lo).norm(), 1e-12);
}

namespace {

bool layer_valid(const LayerParams& p, const char* name, std::string* why) {
  std::ostringstream msg;
  if (!(p.alpha > 0) || !std::isfinite(p.alpha)) msg << name << ".alpha must be > 0 (got " << p.alpha << ")";
  else if (!(p.beta >= p.alpha) || !std::isfinite(p.beta))
    msg << name << ".beta must be >= alpha (got beta " << p.beta << ", alpha " << p.alpha << ")";
  else if (!(p.strain_knee >= 0) || !std::isfinite(p.strain_knee))
    msg << name << ".strain_knee must be >= 0 (got " << p.strain_knee << ")";
  else if (!(p.volume >= 0) || !std::isfinite(p.volume)) msg << name << ".volume must be >= 0 (got " << p.volume << ")";
  if (msg.str().empty()) return true;
  if (why) *why = msg.str();
  return false;
}

// appends one spring; the knee is stored as a length
void add_spring(FaceModel& m, Index i, Index j, const LayerParams& p, SpringLayer layer) {
  const Real rest = (m.node_rest.col(i) - m.node_rest.col(j)).norm();
  m.spring_i.push_back(i);
  m.spring_j.push_back(j);
  m.spring_rest.push_back(rest);
  m.spring_alpha.push_back(p.alpha);
  m.spring_beta.push_back(p.beta);
  m.spring_knee.push_back(p.strain_knee * rest);
  m.spring_layer.push_back(layer);
}

void finish_nodes(FaceModel& m) {
  m.n_nodes = static_cast<Index>(m.node_rest.cols());
  m.n_springs = static_cast<Index>(m.spring_i.size());
  m.mobile_nodes.clear();
  for (Index n = 0; n < m.n_nodes; ++n)
    if (m.node_inv_mass[n] > 0) m.mobile_nodes.push_back(n);
  build_force_layout(m);
}

void add_volume(FaceModel& m, std::initializer_list<Index> nodes, SpringLayer layer, Real stiffness) {
  VolumeElement e;
  e.n_nodes = static_cast<std::uint8_t>(nodes.size());
  std::copy(nodes.begin(), nodes.end(), e.node.begin());
  e.layer = static_cast<std::uint8_t>(layer);
  e.stiffness = stiffness;
  e.rest_volume = element_volume(e, m.node_rest.data());
  m.volumes.push_back(e);
}

}  // namespace

bool LatticeSpec::is_valid(std::string* why) const {
  auto fail = [&](const std::string& s) { if (why) *why = s; return false; };
  if (!(dermis_depth > 0)) return fail("dermis_depth must be > 0");
  if (!(fascia_depth > 0)) return fail("fascia_depth must be > 0");
  if (!(dermis_depth < fascia_depth)) return fail("dermis_depth must be less than fascia_depth (the dermis lies above the fascia)");
  if (!(bone_depth > fascia_depth)) return fail("bone_depth must be greater than fascia_depth");
  if (!(node_mass > 0) || !std::isfinite(node_mass)) return fail("node_mass must be > 0");
  if (!(damping >= 0) || !std::isfinite(damping)) return fail("damping must be >= 0");
  if (!gravity.allFinite()) return fail("gravity must be finite");
  return layer_valid(epidermis, "epidermis", why) && layer_valid(dermis, "dermis", why) &&
         layer_valid(subcutaneous, "subcutaneous", why) && layer_valid(muscle, "muscle", why);
}

bool LatticeSpec::fits(const TriMesh& mesh, std::string* why) const {
  if (mesh.n_vertices() == 0) return true;
  // tissue deeper than a quarter of the face is a typo (the default face's bone lies 0.8 below a
  // face 25.5 across): its columns would cross the head and the solver grind on a meaningless lattice
  const Real size = (mesh.vertices.rowwise().maxCoeff() - mesh.vertices.rowwise().minCoeff()).norm();
  if (bone_depth <= 0.25 * size) return true;
  if (why) {
    std::ostringstream msg;
    msg << "bone_depth " << bone_depth << " is more than a quarter of the face's size (" << size << ", so at most "
        << 0.25 * size << ")";
    *why = msg.str();
  }
  return false;
}

LatticeSpec refined_lattice_spec(const LatticeSpec& input, int levels) {
  LatticeSpec fine = input;
  const Real k = std::pow(4.0, levels);
  fine.epidermis.alpha *= k;
  fine.epidermis.beta *= k;
  for (LayerParams* layer : {&fine.epidermis, &fine.dermis, &fine.subcutaneous, &fine.muscle}) layer->volume *= k;
  return fine;
}

LatticeColumns subdivided_columns(const FaceModel& coarse, const TriMesh& fine, const LatticeSpec& spec) {
  const Index nc = coarse.n_surface, nv = fine.n_vertices();
  const Index fascia0 = nc + coarse.surface.n_triangles(), bone0 = fascia0 + nc;  // build_face_model's layout
  LatticeColumns c;
  c.fascia.resize(3, nv), c.bone.resize(3, nv);
  c.depth_scale.assign(static_cast<std::size_t>(nv), 1.0);
  std::vector<char> known(static_cast<std::size_t>(nv), 0);
  for (Index v = 0; v < std::min(nc, nv); ++v) {
    c.fascia.col(v) = coarse.node_rest.col(fascia0 + v);
    c.bone.col(v) = coarse.node_rest.col(bone0 + v);
    c.depth_scale[v] = spec.fascia_depth > 0 ? (coarse.node_rest.col(v) - c.fascia.col(v)).norm() / spec.fascia_depth : 1.0;
    known[v] = 1;
  }
  if (static_cast<Index>(fine.midpoint_of.size()) == nv)
    for (Index v : subdivision_order(fine)) {
      const auto& [a, b] = fine.midpoint_of[v];
      if (!known[a] || !known[b]) continue;
      c.fascia.col(v) = 0.5 * (c.fascia.col(a) + c.fascia.col(b));
      c.bone.col(v) = 0.5 * (c.bone.col(a) + c.bone.col(b));
      c.depth_scale[v] = 0.5 * (c.depth_scale[a] + c.depth_scale[b]);
      known[v] = 1;
    }
  Matrix3X normals;
  for (Index v = 0; v < nv; ++v)
    if (!known[v]) {  // not made by subdivision of `coarse`: the nominal column along the normal
      if (normals.cols() == 0) normals = vertex_normals(fine, fine.vertices);
      const Vec3 n = normals.col(v);
      c.fascia.col(v) = fine.vertices.col(v) - spec.fascia_depth * n;
      c.bone.col(v) = fine.vertices.col(v) - spec.bone_depth * n;
    }
  return c;
}

Status build_face_model(const std::string& source, const TriMesh& mesh, const LatticeSpec& spec, FaceModel& model,
                        std::vector<std::string>& warnings, const LatticeColumns* columns) {
  std::string why;
  if (!spec.is_valid(&why)) return Status::error(source + ": lattice: " + why);
  const Index nv = mesh.n_vertices(), nt = mesh.n_triangles();
  if (!spec.fits(mesh, &why)) return Status::error(source + ": lattice: " + why);
  FaceModel m;
  m.surface = mesh;
  m.n_surface = nv;
  m.spring_law = spec.spring_law;
  m.gravity = spec.gravity;
  m.has_gravity = spec.gravity.squaredNorm() > 0;

  const Matrix3X tri_n = triangle_normals(mesh, mesh.vertices);
  // column directions: vertex normals smoothed over the mesh, so the columns under thin, strongly
  // curved parts (lips, nostrils) stay roughly parallel instead of crossing
  Matrix3X vert_n = vertex_normals(mesh, mesh.vertices);
  if (columns && (columns->fascia.cols() != nv || columns->bone.cols() != nv ||
                  static_cast<Index>(columns->depth_scale.size()) != nv))
    return Status::error(source + ": lattice columns given for " + std::to_string(columns->fascia.cols()) +
                         " vertices, the mesh has " + std::to_string(nv));
  if (!columns) {
    const auto edges0 = mesh_edges(mesh);
    for (int it = 0; it < spec.normal_smoothing; ++it) {
      Matrix3X sum = vert_n;
      for (const auto& e : edges0) {
        sum.col(e.a) += vert_n.col(e.b);
        sum.col(e.b) += vert_n.col(e.a);
      }
      for (Index v = 0; v < nv; ++v) {
        const Real len = sum.col(v).norm();
        if (len > 0) vert_n.col(v) = sum.col(v) / len;
      }
    }
  }
  std::vector<int> vertex_use(nv, 0);
  for (Index t = 0; t < nt; ++t)
    for (int k = 0; k < 3; ++k) ++vertex_use[mesh.triangles(k, t)];

  // node layout: epidermis (mesh vertices) | dermis (one per triangle) | fascia | bone (one per vertex)
  const Index dermis0 = nv, fascia0 = nv + nt, bone0 = nv + nt + nv;
  const Index n_nodes = bone0 + nv;
  m.node_rest.resize(3, n_nodes);
  m.node_layer.assign(n_nodes, NodeLayer::epidermis);
  m.node_mass.assign(n_nodes, spec.node_mass);
  m.node_inv_mass.assign(n_nodes, 1.0 / spec.node_mass);
  m.node_damping.assign(n_nodes, spec.damping);
  m.vertex_fascia.assign(nv, -1);
  m.vertex_bone.assign(nv, -1);
  int n_unused = 0;
  for (Index v = 0; v < nv; ++v) {
    m.node_rest.col(v) = mesh.vertices.col(v);
    m.node_layer[fascia0 + v] = NodeLayer::fascia;
    m.node_layer[bone0 + v] = NodeLayer::bone;
    m.node_inv_mass[bone0 + v] = 0;  // fixed in bone
    if (vertex_use[v] == 0) {
      // a vertex no triangle uses has no tissue under it: keep it still
      ++n_unused;
      m.node_inv_mass[v] = m.node_inv_mass[fascia0 + v] = 0;
    } else {
      m.vertex_fascia[v] = fascia0 + v;
      m.vertex_bone[v] = bone0 + v;
    }
  }
  if (n_unused) warnings.push_back(source + ": " + std::to_string(n_unused) + " vertex(es) used by no triangle are held fixed");
  for (Index t = 0; t < nt; ++t) m.node_layer[dermis0 + t] = NodeLayer::dermis;

  // place the lower layers; where the surface is thin and strongly curved (lips, nostrils) the
  // nominal depths would fold elements inside out, so those vertices get a locally shallower column
  // (with given columns: surface -> fascia and surface -> bone vectors, scaled the same way)
  std::vector<Real> depth_scale(nv, 1.0);
  Matrix3X to_fascia = spec.fascia_depth * vert_n, to_bone = spec.bone_depth * vert_n;
  std::vector<Real> base_scale(nv, 1.0);
  if (columns) {
    to_fascia = mesh.vertices - columns->fascia, to_bone = mesh.vertices - columns->bone;
    base_scale = columns->depth_scale;
  }
  auto place = [&] {
    for (Index v = 0; v < nv; ++v) {
      const Vec3 p = mesh.vertices.col(v);
      m.node_rest.col(fascia0 + v) = p - depth_scale[v] * to_fascia.col(v);
      m.node_rest.col(bone0 + v) = p - depth_scale[v] * to_bone.col(v);
    }
    for (Index t = 0; t < nt; ++t) {
      const Index a = mesh.triangles(0, t), b = mesh.triangles(1, t), c = mesh.triangles(2, t);
      const Vec3 centroid = (mesh.vertices.col(a) + mesh.vertices.col(b) + mesh.vertices.col(c)) / 3.0;
      const Real scale = std::min({depth_scale[a] * base_scale[a], depth_scale[b] * base_scale[b],
                                   depth_scale[c] * base_scale[c]});
      m.node_rest.col(dermis0 + t) = centroid - scale * spec.dermis_depth * tri_n.col(t);
    }
  };
  auto folded = [&](Index t) {
    const Index a = mesh.triangles(0, t), b = mesh.triangles(1, t), c = mesh.triangles(2, t);
    const Real top = tet_volume(m.node_rest.col(a), m.node_rest.col(b), m.node_rest.col(c), m.node_rest.col(dermis0 + t));
    const Vec3 nf = (m.node_rest.col(fascia0 + b) - m.node_rest.col(fascia0 + a))
                        .cross(m.node_rest.col(fascia0 + c) - m.node_rest.col(fascia0 + a));
    const Vec3 nb = (m.node_rest.col(bone0 + b) - m.node_rest.col(bone0 + a))
                        .cross(m.node_rest.col(bone0 + c) - m.node_rest.col(bone0 + a));
    const Real area2 = (m.node_rest.col(b) - m.node_rest.col(a)).cross(m.node_rest.col(c) - m.node_rest.col(a)).norm();
    // the lower triangles must face the same way and keep at least a tenth of the surface area
    return !(top < 0) || nf.dot(tri_n.col(t)) <= 0.1 * area2 || nb.dot(tri_n.col(t)) <= 0.1 * area2;
  };
  place();
  int rounds = 0;
  for (; rounds < 40; ++rounds) {
    bool any = false;
    for (Index t = 0; t < nt; ++t)
      if (folded(t)) {
        any = true;
        for (int k = 0; k < 3; ++k) depth_scale[mesh.triangles(k, t)] *= 0.85;
      }
    if (!any) break;
    place();
  }
  {
    int n_thinned = 0;
    Real min_scale = 1;
    for (Real sc : depth_scale) {
      n_thinned += sc < 1;
      min_scale = std::min(min_scale, sc);
    }
    if (n_thinned) {
      std::ostringstream msg;
      msg << source << ": " << n_thinned << " vertex(es) on thin, curved parts got shallower tissue columns (down to "
          << std::lround(100 * min_scale) << "% of the nominal depths) so no element folds inside out";
      warnings.push_back(msg.str());
    }
  }

  // springs, layer by layer (Fig. 3)
  const auto edges = mesh_edges(mesh);
  for (const auto& e : edges) add_spring(m, e.a, e.b, spec.epidermis, SpringLayer::epidermis);
  for (Index t = 0; t < nt; ++t)
    for (int k = 0; k < 3; ++k) add_spring(m, mesh.triangles(k, t), dermis0 + t, spec.dermis, SpringLayer::dermis);
  for (Index t = 0; t < nt; ++t)
    for (int k = 0; k < 3; ++k)
      add_spring(m, dermis0 + t, fascia0 + mesh.triangles(k, t), spec.subcutaneous, SpringLayer::subcutaneous);
  for (Index v = 0; v < nv; ++v)
    if (vertex_use[v]) add_spring(m, fascia0 + v, bone0 + v, spec.muscle, SpringLayer::muscle);
  // cross-struts in both directions so the fascia resists shear and the lattice stays mirror-symmetric
  for (const auto& e : edges) {
    add_spring(m, fascia0 + e.a, bone0 + e.b, spec.muscle, SpringLayer::muscle);
    add_spring(m, fascia0 + e.b, bone0 + e.a, spec.muscle, SpringLayer::muscle);
  }

  // volume elements: dermal tetrahedra, the cutaneous/subcutaneous prism and the muscle-layer prism
  for (Index t = 0; t < nt; ++t) {
    const Index a = mesh.triangles(0, t), b = mesh.triangles(1, t), c = mesh.triangles(2, t);
    if (spec.dermis.volume > 0) add_volume(m, {a, b, c, dermis0 + t}, SpringLayer::dermis, spec.dermis.volume);
    if (spec.subcutaneous.volume > 0)
      add_volume(m, {a, b, c, fascia0 + a, fascia0 + b, fascia0 + c}, SpringLayer::subcutaneous, spec.subcutaneous.volume);
    if (spec.muscle.volume > 0)
      add_volume(m, {fascia0 + a, fascia0 + b, fascia0 + c, bone0 + a, bone0 + b, bone0 + c}, SpringLayer::muscle,
                 spec.muscle.volume);
  }

  // anything still folded after thinning is an error the user must fix
  for (Index t = 0; t < nt; ++t)
    if (folded(t)) {
      std::ostringstream msg;
      msg << source << ": triangle " << t << " (vertices " << mesh.triangles(0, t) << ", " << mesh.triangles(1, t) << ", "
          << mesh.triangles(2, t) << ") folds inside out under the lattice depths (dermis_depth " << spec.dermis_depth
          << ", fascia_depth " << spec.fascia_depth << ", bone_depth " << spec.bone_depth << "); use smaller depths";
      return Status::error(msg.str());
    }

  finish_nodes(m);
  model = std::move(m);
  return Status::success();
}

bool BoxLatticeSpec::is_valid(std::string* why) const {
  auto fail = [&](const std::string& s) { if (why) *why = s; return false; };
  if (nx < 2 || ny < 2 || nz < 2) return fail("nx, ny and nz must each be >= 2");
  if (static_cast<long>(nx) * ny * nz > 5'000'000) return fail("the lattice has more than 5,000,000 nodes");
  if (!(spacing > 0)) return fail("spacing must be > 0");
  if (!(node_mass > 0)) return fail("node_mass must be > 0");
  if (!(damping >= 0)) return fail("damping must be >= 0");
  if (fixed != "corners" && fixed != "bottom" && fixed != "none")
    return fail("fixed must be \"corners\", \"bottom\" or \"none\" (got \"" + fixed + "\")");
  return layer_valid(springs, "springs", why);
}

Status build_box_lattice(const BoxLatticeSpec& spec, FaceModel& model) {
  std::string why;
  if (!spec.is_valid(&why)) return Status::error("lattice: " + why);
  FaceModel m;
  m.spring_law = spec.spring_law;
  m.gravity = spec.gravity;
  m.has_gravity = spec.gravity.squaredNorm() > 0;
  const Index nx = spec.nx, ny = spec.ny, nz = spec.nz, n = nx * ny * nz;
  auto id = [&](Index i, Index j, Index k) { return (k * ny + j) * nx + i; };
  m.node_rest.resize(3, n);
  m.node_layer.assign(n, NodeLayer::lattice);
  m.node_mass.assign(n, spec.node_mass);
  m.node_inv_mass.assign(n, 1.0 / spec.node_mass);
  m.node_damping.assign(n, spec.damping);
  const Vec3 centre(0.5 * (nx - 1), 0.5 * (ny - 1), 0.5 * (nz - 1));
  for (Index k = 0; k < nz; ++k)
    for (Index j = 0; j < ny; ++j)
      for (Index i = 0; i < nx; ++i) {
        const Index v = id(i, j, k);
        m.node_rest.col(v) = spec.spacing * (Vec3(i, j, k) - centre);
        const bool corner = (i == 0 || i == nx - 1) && (j == 0 || j == ny - 1) && (k == 0 || k == nz - 1);
        if ((spec.fixed == "corners" && corner) || (spec.fixed == "bottom" && j == 0)) m.node_inv_mass[v] = 0;
      }
  // edges along the axes, then both diagonals of every cell face (cross-struts, Fig. 2 / §3.3)
  const SpringLayer L = SpringLayer::lattice;
  for (Index k = 0; k < nz; ++k)
    for (Index j = 0; j < ny; ++j)
      for (Index i = 0; i < nx; ++i) {
        if (i + 1 < nx) add_spring(m, id(i, j, k), id(i + 1, j, k), spec.springs, L);
        if (j + 1 < ny) add_spring(m, id(i, j, k), id(i, j + 1, k), spec.springs, L);
        if (k + 1 < nz) add_spring(m, id(i, j, k), id(i, j, k + 1), spec.springs, L);
        if (!spec.cross_struts) continue;
        if (i + 1 < nx && j + 1 < ny) {
          add_spring(m, id(i, j, k), id(i + 1, j + 1, k), spec.springs, L);
          add_spring(m, id(i + 1, j, k), id(i, j + 1, k), spec.springs, L);
        }
        if (i + 1 < nx && k + 1 < nz) {
          add_spring(m, id(i, j, k), id(i + 1, j, k + 1), spec.springs, L);
          add_spring(m, id(i + 1, j, k), id(i, j, k + 1), spec.springs, L);
        }
        if (j + 1 < ny && k + 1 < nz) {
          add_spring(m, id(i, j, k), id(i, j + 1, k + 1), spec.springs, L);
          add_spring(m, id(i, j + 1, k), id(i, j, k + 1), spec.springs, L);
        }
      }
  // optional volume term: each cell as two prisms (bottom triangle at y = j, top at y = j + 1)
  if (spec.springs.volume > 0)
    for (Index k = 0; k + 1 < nz; ++k)
      for (Index j = 0; j + 1 < ny; ++j)
        for (Index i = 0; i + 1 < nx; ++i) {
          const Index b00 = id(i, j, k), b10 = id(i + 1, j, k), b11 = id(i + 1, j, k + 1), b01 = id(i, j, k + 1);
          const Index t00 = id(i, j + 1, k), t10 = id(i + 1, j + 1, k), t11 = id(i + 1, j + 1, k + 1), t01 = id(i, j + 1, k + 1);
          add_volume(m, {t00, t10, t11, b00, b10, b11}, L, spec.springs.volume);
          add_volume(m, {t00, t11, t01, b00, b11, b01}, L, spec.springs.volume);
        }

  // surface for export: every node is a vertex; the six box faces as triangles, outward
  m.n_surface = n;
  std::vector<Eigen::Vector3i> tris;
  auto quad = [&](Index a, Index b, Index c, Index d) {  // counter-clockwise seen from outside
    tris.emplace_back(a, b, c);
    tris.emplace_back(a, c, d);
  };
  for (Index j = 0; j + 1 < ny; ++j)
    for (Index i = 0; i + 1 < nx; ++i) {
      quad(id(i, j, nz - 1), id(i + 1, j, nz - 1), id(i + 1, j + 1, nz - 1), id(i, j + 1, nz - 1));  // +z
      quad(id(i, j, 0), id(i, j + 1, 0), id(i + 1, j + 1, 0), id(i + 1, j, 0));                      // -z
    }
  for (Index k = 0; k + 1 < nz; ++k)
    for (Index i = 0; i + 1 < nx; ++i) {
      quad(id(i, ny - 1, k), id(i, ny - 1, k + 1), id(i + 1, ny - 1, k + 1), id(i + 1, ny - 1, k));  // +y
      quad(id(i, 0, k), id(i + 1, 0, k), id(i + 1, 0, k + 1), id(i, 0, k + 1));                      // -y
    }
  for (Index k = 0; k + 1 < nz; ++k)
    for (Index j = 0; j + 1 < ny; ++j) {
      quad(id(nx - 1, j, k), id(nx - 1, j + 1, k), id(nx - 1, j + 1, k + 1), id(nx - 1, j, k + 1));  // +x
      quad(id(0, j, k), id(0, j, k + 1), id(0, j + 1, k + 1), id(0, j + 1, k));                      // -x
    }
  m.surface.vertices = m.node_rest;
  m.surface.triangles.resize(3, static_cast<Index>(tris.size()));
  for (std::size_t t = 0; t < tris.size(); ++t) m.surface.triangles.col(static_cast<Index>(t)) = tris[t];
  m.vertex_fascia.assign(n, -1);
  m.vertex_bone.assign(n, -1);
  finish_nodes(m);
  model = std::move(m);
  return Status::success();
}

TriMesh make_flat_patch(Index nx, Index ny, Real spacing) {
  TriMesh mesh;
  mesh.vertices.resize(3, nx * ny);
  for (Index j = 0; j < ny; ++j)
    for (Index i = 0; i < nx; ++i)
      mesh.vertices.col(j * nx + i) = Vec3(spacing * (i - 0.5 * (nx - 1)), spacing * (j - 0.5 * (ny - 1)), 0.0);
  std::vector<Eigen::Vector3i> tris;
  for (Index j = 0; j + 1 < ny; ++j)
    for (Index i = 0; i + 1 < nx; ++i) {
      const Index a = j * nx + i, b = a + 1, c = a + nx + 1, d = a + nx;
      // diagonals mirror across both mid-lines so the patch is left/right and up/down symmetric
      const bool flip = (2 * i + 1 < nx - 1) != (2 * j + 1 < ny - 1);
      if (flip) { tris.emplace_back(a, b, d); tris.emplace_back(b, c, d); }
      else { tris.emplace_back(a, b, c); tris.emplace_back(a, c, d); }
    }
  mesh.triangles.resize(3, static_cast<Index>(tris.size()));
  for (std::size_t t = 0; t < tris.size(); ++t) mesh.triangles.col(static_cast<Index>(t)) = tris[t];
  return mesh;
}

}  // namespace physface
