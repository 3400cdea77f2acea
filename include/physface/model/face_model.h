#pragma once
// The immutable physical model (T&W90 §3): nodes, biphasic springs, volume elements, muscle drives
// and the jaw hinge. Built once by build_face_model() / build_box_lattice(), const afterwards.
// Arrays are flat and named object_field; spring data is structure-of-arrays so the force loop
// streams through memory (see src/sim/forces.cpp).
#include <array>
#include <cstddef>
#include <new>
#include <string>
#include <vector>

#include "physface/core/types.h"
#include "physface/mesh/tri_mesh.h"
#include "physface/model/eyes.h"

namespace physface {

/// Node layers of the trilayer lattice (Fig. 3), top to bottom. `lattice` marks generic nodes of
/// the hexahedral test lattice (Fig. 2).
enum class NodeLayer : std::uint8_t { epidermis = 0, dermis = 1, fascia = 2, bone = 3, lattice = 4 };
/// Spring layers: epidermis edges, dermal tetrahedra, subcutaneous (dermis -> fascia),
/// muscle layer (fascia -> bone), and generic lattice springs.
enum class SpringLayer : std::uint8_t { epidermis = 0, dermis = 1, subcutaneous = 2, muscle = 3, lattice = 4 };
constexpr int kNumNodeLayers = 5;
constexpr int kNumSpringLayers = 5;
const char* node_layer_name(NodeLayer layer);
const char* spring_layer_name(SpringLayer layer);

/// How eq. 3's two stiffnesses join at the knee. `paper`: stiffness jumps from alpha to beta at
/// e = e_c, so the force jumps too (eq. 3 as printed). `continuous`: force alpha*e up to e_c, then
/// alpha*e_c + beta*(e - e_c) -- the piecewise-linear curve of Fig. 1, with no force jump.
enum class SpringLaw : std::uint8_t { continuous = 0, paper = 1 };

/// A volume element: a tetrahedron (4 nodes) or a triangular prism (6 nodes: top triangle, then the
/// bottom triangle under it). Volume of a prism = sum of three tetrahedra (see forces.cpp).
struct VolumeElement {
  std::array<Index, 6> node{};  // tetrahedra use the first four
  std::uint8_t n_nodes = 4;
  std::uint8_t layer = 0;       // SpringLayer of the tissue it holds
  Real rest_volume = 0;         // signed, at rest
  Real stiffness = 0;           // bulk-modulus-like weight k_v (force / length^2)
};

/// A muscle-driven node: a fascia node pulled toward target = rest (+ jaw motion) + sum_i c_i b_ij m_i
/// by a zero-length spring of stiffness `stiffness` (see docs/model.md, "how muscles enter").
struct DriveNode {
  Index node = -1;
  Real stiffness = 0;
  Real jaw_weight = 0;  // fraction of the jaw angle its target follows (0: skull, 1: mandible)
};

// ---- precomputed force layout (built once by build_force_layout, immutable afterwards) ----
// The force kernels in src/sim/forces.cpp do not read the arrays above in model order: they read
// this copy, reordered and padded for SIMD. It is derived data only (nothing public is renumbered)
// and is used only while its counts still match the model, so hand-built models (tests) simply fall
// back to the plain loops.

/// std::allocator with 64-byte (cache line / zmm) alignment, for the SIMD layout and work buffers.
template <class T>
struct AlignedAllocator {
  using value_type = T;
  static constexpr std::align_val_t kAlign{64};
  AlignedAllocator() = default;
  template <class U>
  AlignedAllocator(const AlignedAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) { return static_cast<T*>(::operator new(n * sizeof(T), kAlign)); }
  void deallocate(T* p, std::size_t) noexcept { ::operator delete(p, kAlign); }
  template <class U>
  bool operator==(const AlignedAllocator<U>&) const noexcept { return true; }
};
template <class T>
using AlignedVector = std::vector<T, AlignedAllocator<T>>;

struct FaceModel;

/// Spring and volume data in kernel order. Node references are offsets 4*node into AoS4 buffers
/// (x, y, z, pad per node) of n_nodes + n_sinks() entries; the extra "sink" nodes absorb padding slots.
/// Every array is padded to a multiple of kBlock with inert slots (zero stiffness, sink
/// node), so the SIMD loops have no remainder.
struct ForceLayout {
  static constexpr Index kBlock = 8;
  Index n_nodes = -1, n_springs = -1, n_volumes = -1;  // model counts this layout was built for
  // the springs in neither cells nor fans, ordered so that no node repeats within a short window
  // (independent scatter updates); the arrays hold kBlock more inert slots than spring_slots
  Index spring_slots = 0;
  AlignedVector<std::uint32_t> spring_oi, spring_oj;
  AlignedVector<Real> spring_rest;
  AlignedVector<std::uint32_t> spring_class;  // see class_alpha
  // spring classes: the distinct (alpha, beta, knee / rest) of the fans and the plain list (class 0:
  // inert, all zero; padded to a multiple of 8). Those lists store a rest length and a class id per
  // slot, 12 bytes instead of 32: on large models the kernels stream their parameters from memory,
  // and the stream was what bounded them. A model has a few (the lattice's layers), so the
  // AVX-512 kernels hold the table in registers.
  Index n_classes = 1;
  AlignedVector<Real> class_alpha, class_beta, class_knee_ratio;
  // cells of the trilayer lattice, gathered once for seven nodes (a b c d fa fb fc): the
  // tetrahedron (a b c d), the prism (a b c fa fb fc), the springs d-a d-b d-c d-fa d-fb d-fc and
  // the springs a-b b-c c-a along the triangle if no earlier cell took them (else inert slots, of
  // rest length 0; an edge of rest length 0 is never taken).
  // Stored in packs of kBlock cells, everything of one pack contiguous so that the kernel reaches
  // it from one pointer at fixed offsets (few live registers, no spills): node slot a (0..6) of
  // cell e at cell_o[(e / kBlock * 7 + a) * kBlock + e % kBlock], row r of its parameters at
  // cell_param[(e / kBlock * kCellRows + r) * kBlock + e % kBlock]: rows 0..8 the rest lengths of
  // springs 0..8 in the order above, rows 9..12 the tetrahedron's scale and 6 V0, then the
  // prism's. Every cell's spring k has alpha, beta and knee / rest of cell_alpha[k] etc. (cells
  // that do not fit are left to the generic lists): 104 bytes of parameters per cell instead of
  // 320, the stream that bounds large models (an inert edge is told by its zero rest length; with
  // three rows of on/off flags it was 128 bytes, and the 601k face's one-thread step 4-9% slower;
  // no change at 151k springs or on the default face). Springs and elements in cells are not
  // listed below.
  static constexpr int kCellRows = 13;
  Index cell_slots = 0;
  // models with at least kPrefetchMinNodes nodes, whose position and force buffers (32 bytes per
  // node each) are far beyond the 1 MB L2, have the cell kernel prefetch the next pack's node
  // lines in both buffers while it computes this one: the gathers and scatter-adds otherwise
  // wait on the L3 or memory (measured on the face refined 3x, 137,370 nodes: steps 1.2-1.7x
  // faster on one thread, 1.35-1.4x on two; no gain at 34,602 nodes, and 8-20% slower on the
  // default face, where everything is in the L2)
  static constexpr Index kPrefetchMinNodes = 65536;
  bool prefetch_cells = false;
  AlignedVector<std::uint32_t> cell_o;
  AlignedVector<Real> cell_param;
  std::array<Real, 9> cell_alpha{}, cell_beta{}, cell_knee_ratio{};
  // offset runs: springs between nodes i and i + d for a range of consecutive i (the rows of a
  // regular lattice), found from the node ids alone. Evaluated in
  // structure-of-arrays form from contiguous loads of a copy of the positions: no gathers,
  // transposes or scatters per spring. Slot s of run r joins window nodes lo + s and lo + s + d
  // (window node w is node run_window_lo + w); its rest length is run_rest[first_slot + s], and
  // bit k of run_on[(first_slot + s) / 8] is 0 for an inert gap; a run's springs share one class
  // (cls), so the parameters stay in registers. The kernels copy the positions
  // of run_nodes (node ranges lo, hi, ... holding a run spring's end) into the window, sum the
  // forces there (one accumulator per end, so no store waits on an overlapping one) and add
  // them back for the same nodes; the window's other entries stay zero.
  struct OffsetRun {
    Index first_slot = 0, slots = 0, lo = 0, d = 0;
    std::uint32_t cls = 0;
  };
  std::vector<OffsetRun> runs;
  AlignedVector<Real> run_rest;
  std::vector<std::uint8_t> run_on;
  Index run_springs = 0, run_window_lo = 0, run_window = 0;
  std::vector<Index> run_nodes;
  /// Doubles of ForceBuffers::run_soa one layout needs (positions and two accumulators, 3 each).
  Index run_buffer_size() const { return runs.empty() ? 0 : 9 * run_stride(); }
  Index run_stride() const { return (run_window + 2 * kBlock + 7) / 8 * 8; }
  // fans: groups of four springs sharing their first node (the rest of the muscle layer's
  // fascia -> bone springs): fan_oi[g] for group g = slot / 4, fan_oj and parameters per slot;
  // the arrays hold kBlock more inert slots than fan_slots (read ahead by the pipelined loops)
  Index fan_slots = 0;
  AlignedVector<std::uint32_t> fan_oi, fan_oj;
  AlignedVector<Real> fan_rest;
  AlignedVector<std::uint32_t> fan_class;
  // the other volume elements by kind; node slot a of element e at [a * slots + e]
  Index tet_slots = 0, prism_slots = 0;
  AlignedVector<std::uint32_t> tet_o, prism_o;
  AlignedVector<Real> tet_scale, tet_rest6;      // -k / (36 |V0|), 6 V0 (forces from 6V and grad 6V)
  AlignedVector<Real> prism_scale, prism_rest6;

  // parallel force evaluation, for models with at least kParallelMinSprings springs: the nodes
  // are cut in two halves at the median of the rest lattice along the axis that keeps each half
  // most contiguous in node order (x on the refined face, z on the box lattice); parts[0] and parts[1] hold the
  // springs and elements with every node in one half (run concurrently, sink nodes n_nodes + 1
  // and n_nodes + 2), parts[2] those across the cut (run after both, sink n_nodes), and the lists
  // above are empty. Each node sums its terms in the same order on any number of threads, so
  // results are bit-identical on 1 and 2 threads (and run to run).
  static constexpr Index kParallelMinSprings = 30000;
  std::vector<ForceLayout> parts;
  // the nodes of each half as runs of consecutive ids (lo, hi, lo, hi, ...), exactly (half_nodes)
  // and in whole blocks of four owned by the half of their first node (half_early, half_late): each
  // thread copies its half's positions in and runs the output pass over the blocks whose forces its
  // half wrote, so that cache lines stay on one core (with each half's nodes contiguous in memory,
  // as on the refined face: see reorder_for_locality). A block is late if it holds a node of a term
  // across the cut or nodes of both halves (output from both halves' accumulators), else early
  // (from its half's alone).
  std::vector<Index> half_nodes[2], half_early[2], half_late[2];
  std::vector<std::uint8_t> node_half;  // the half (0 or 1) of each node
  /// Sink nodes after the n_nodes real ones in the AoS4 buffers (1, or 3 with parts).
  Index n_sinks() const { return parts.empty() ? 1 : 3; }

  /// True if the layout describes `model` (same node, spring and volume counts).
  bool matches(const FaceModel& model) const;
};

struct FaceModel {
  std::string name;  // scene name, used in messages

  // ---- nodes (n_nodes) ----
  Index n_nodes = 0;
  Matrix3X node_rest;                  // (3 x n_nodes) rest positions
  std::vector<Real> node_mass;         // (n_nodes)
  std::vector<Real> node_inv_mass;     // (n_nodes) 0 marks a node fixed in bone / constrained
  std::vector<Real> node_damping;      // (n_nodes) gamma_i of eq. 4
  std::vector<NodeLayer> node_layer;   // (n_nodes)
  std::vector<Index> mobile_nodes;     // ids with inv_mass > 0, ascending

  // ---- springs (n_springs), structure of arrays ----
  Index n_springs = 0;
  std::vector<Index> spring_i, spring_j;  // node ids
  std::vector<Real> spring_rest;          // l_k
  std::vector<Real> spring_alpha;         // small-strain stiffness alpha_k (force / length)
  std::vector<Real> spring_beta;          // large-strain stiffness beta_k  (force / length)
  std::vector<Real> spring_knee;          // e_k^c as a length (strain knee * rest length)
  std::vector<SpringLayer> spring_layer;
  SpringLaw spring_law = SpringLaw::continuous;

  // ---- volume elements ----
  std::vector<VolumeElement> volumes;

  // ---- external forces ----
  Vec3 gravity = Vec3::Zero();  // acceleration; applied only when non-zero
  bool has_gravity = false;

  // ---- surface: the epidermis is nodes 0..n_surface-1, in the input mesh's vertex order ----
  TriMesh surface;                  // rest epidermis, render/export topology
  Index n_surface = 0;
  std::vector<Index> vertex_fascia;  // surface vertex -> fascia node under it (-1 if none)
  std::vector<Index> vertex_bone;    // surface vertex -> bone node under it (-1 if none)

  // ---- muscle drives (filled by attach_muscles) ----
  std::vector<DriveNode> drives;

  // ---- jaw hinge: bone nodes that rotate with the mandible ----
  bool has_jaw = false;
  Vec3 jaw_pivot = Vec3::Zero();       // a point on the hinge axis (between the two TMJs)
  Vec3 jaw_axis = Vec3::UnitX();       // unit hinge axis; positive angle opens the mouth
  std::vector<Index> jaw_nodes;        // prescribed nodes (bone) that rotate with the jaw
  std::vector<Real> jaw_node_weight;   // per jaw node: fraction of the jaw angle (tapers at the region edge)
  std::vector<std::uint8_t> surface_on_jaw;  // (n_surface) 1 if the vertex belongs to the jaw region

  // ---- eyeballs and the lids' contact with them (filled by attach_eye_contact) ----
  // The lid skin slides over the eyeballs: a contact node nearer its ball's centre than the contact
  // radius is pushed out along the radius by a penalty spring, f = k (R - d) n, energy k (R - d)^2 / 2.
  // Empty (no pass) for scenes without eyes.
  bool has_eyes = false;
  EyeFit eyes;                          // the fitted balls, as drawn
  std::array<Eyeball, 2> contact_ball;  // the same centres, radius just outside the drawn ball
  std::vector<Index> contact_nodes;     // ascending node ids that may touch a ball (the lids)
  std::vector<std::uint8_t> contact_node_ball;  // per contact node: its ball (0 right, 1 left)
  Real contact_stiffness = 0;           // k (force / length)
  // the lid margins' contact with each other, so closed lids meet and never cross: pairs (upper,
  // lower) of margin vertices facing each other across an opening; the upper may come down to
  // lid_gap from the lower along their rest direction e (lower -> upper), not nearer: with
  // g = (x_upper - x_lower) . e < lid_gap, f = k (lid_gap - g) e on the upper and -f on the lower
  std::vector<std::array<Index, 2>> lid_pairs;
  std::vector<Vec3> lid_pair_dir;
  Real lid_gap = 0.04;

  // ---- force kernel layout (derived from the above by build_force_layout; see ForceLayout) ----
  ForceLayout force_layout;

  bool has_volume() const { return !volumes.empty(); }
  bool has_drives() const { return !drives.empty(); }
  bool has_eye_contact() const { return !contact_nodes.empty() && contact_stiffness > 0; }
  /// Largest extent of the rest lattice, for relative tolerances and watchdog limits.
  Real size() const;
};

/// Builds model.force_layout from the springs and volume elements (defined in src/sim/forces.cpp).
/// Called once when a model is finished; call it again after editing a model by hand.
/// `offset_runs` false leaves every spring to the generic kernels (for measuring what the runs gain).
void build_force_layout(FaceModel& model, bool offset_runs = true);

/// Per-layer spring parameters (T&W90 eq. 1-3).
struct LayerParams {
  Real alpha = 0.49;       // small-strain stiffness (force / length)
  Real beta = 0.49;        // large-strain stiffness, >= alpha
  Real strain_knee = 0.0;  // e_c / rest length; 0 with beta == alpha means a linear spring
  Real volume = 0.0;       // volume-restoration weight k_v for this layer's elements (0 = none)
};

/// Everything needed to assemble the trilayer lattice from a surface mesh (§5.1).
struct LatticeSpec {
  // the defaults are the default face's, as docs/scenes.md lists them (a test checks the two agree)
  Real dermis_depth = 0.15;  // centroid -> dermis node, along the inward triangle normal
  Real fascia_depth = 0.45;  // surface vertex -> fascia node, along the inward vertex normal
  Real bone_depth = 0.8;     // surface vertex -> bone node
  int normal_smoothing = 16; // rounds of neighbour averaging of the column directions
  LayerParams epidermis{0.8, 0.8, 0.0, 0.0};
  LayerParams dermis{0.49, 4.9, 0.15, 5.0};
  LayerParams subcutaneous{0.15, 1.5, 0.3, 2.0};
  LayerParams muscle{0.4, 1.0, 0.5, 0.0};    // soft enough that muscles slide the fascia over the bone
  Real node_mass = 0.02;     // m_i (paper: 0.02)
  Real damping = 0.5;        // gamma_i (paper: 0.5)
  SpringLaw spring_law = SpringLaw::continuous;
  Vec3 gravity = Vec3::Zero();

  bool is_valid(std::string* why) const;
  /// The depths fit the mesh: the bone at most a quarter of its bounding box diagonal deep.
  bool fits(const TriMesh& mesh, std::string* why) const;
};

/// The tissue constants of a lattice refined `levels` times by midpoint subdivision, so that it
/// stands for the same tissue as the input's lattice (docs/model.md, "Refined faces"). Each level
/// has 4x the nodes per area with the tissue depth unchanged; keeping every per-node quantity
/// (mass, damping, drives, the springs that cross the layers) as it is, the energy per area of a
/// strain field stays the input's only if the epidermis springs (along the surface, half as long)
/// and the volume weights (elements of a quarter of the volume) are 4x stiffer per level. Without
/// this, a refine-2 face's skin was 16x softer than its other layers and its elements inverted.
LatticeSpec refined_lattice_spec(const LatticeSpec& input, int levels);

/// Where a lattice's lower layers go under each surface vertex: its fascia and bone nodes
/// (3 x n_vertices each) and the depth scale the dermis nodes of its triangles use (1 = nominal).
struct LatticeColumns {
  Matrix3X fascia, bone;
  std::vector<Real> depth_scale;
};

/// The columns of `coarse` (a lattice built on the mesh that `fine` was subdivided from, whose
/// vertices keep their ids in `fine`) carried to every vertex of `fine` through fine.midpoint_of:
/// a new vertex's fascia and bone nodes at the midpoint of its two parents'. The fine lattice is
/// then a subdivision of the coarse one, with no thinner columns than it: smoothing the normals
/// on the fine mesh instead smooths over a smaller area, and on the default face that left
/// columns at the mouth corners at 2% depth and prisms that inverted as the jaw opened.
LatticeColumns subdivided_columns(const FaceModel& coarse, const TriMesh& fine, const LatticeSpec& spec);

/// Builds the trilayer lattice under `mesh` (§5.1, Fig. 3). Epidermis nodes keep the mesh's vertex
/// ids. Fails (with a message naming `source`) if a depth folds an element inside out. `columns`
/// (optional) places the fascia and bone layers instead of the smoothed normals and nominal depths.
Status build_face_model(const std::string& source, const TriMesh& mesh, const LatticeSpec& spec,
                        FaceModel& model, std::vector<std::string>& warnings,
                        const LatticeColumns* columns = nullptr);

/// Parameters of the hexahedral test lattice of Fig. 2.
struct BoxLatticeSpec {
  Index nx = 7, ny = 3, nz = 7;  // nodes per axis
  Real spacing = 1.0;
  bool cross_struts = true;      // both diagonals on every face of every cell
  LayerParams springs{10.0, 10.0, 0.0, 0.0};
  Real node_mass = 0.02;
  Real damping = 0.5;
  SpringLaw spring_law = SpringLaw::continuous;
  Vec3 gravity{0, -1, 0};
  std::string fixed = "corners";  // "corners" | "bottom" | "none"

  bool is_valid(std::string* why) const;
};

/// Builds the Fig. 2 lattice: a box of nx*ny*nz nodes, edge springs, face cross-struts, the eight
/// corners fixed (or the bottom layer). Its surface (for export) is the box's outer quads split.
Status build_box_lattice(const BoxLatticeSpec& spec, FaceModel& model);

/// A flat rectangular surface, centred on the origin in the x-y plane, facing +z, with nx*ny
/// vertices, triangulated symmetrically (the Fig. 4 patch is the trilayer lattice under it).
TriMesh make_flat_patch(Index nx, Index ny, Real spacing);

}  // namespace physface
