// Force terms of T&W90 eq. 4, written for speed.
//
// Rationale. The plain single-pass loops (add_spring_forces, add_volume_forces) stay as the
// reference; everything else runs over model.force_layout (built once per model, see face_model.h):
//
// * Buffers: positions are copied into an aligned AoS4 buffer x4 (x, y, z, 0 per node) and all
//   forces accumulate into an AoS4 buffer f4, so a gather is one aligned load and a scatter one
//   load-add-store that never splits a cache line; an extra "sink" node absorbs the inert slots
//   that pad every list to a multiple of 8. Direct unaligned loads from the xyz-interleaved state
//   were measured ~25% slower on the spring loop (line splits), and the last node needs a guard.
// * Cells: the trilayer lattice repeats one pattern per triangle, a tetrahedron (a b c d), the
//   prism (a b c fa fb fc) below it, six springs from the dermal node d and the three epidermis
//   edges. build_force_layout finds these from the topology alone (no face-specific input) and the
//   cell kernel gathers and scatters the 7 nodes once instead of ~40 times; node a's force is
//   minus the sum of the others (translation invariance). On the face: 852 cells holding all
//   volume elements and 6,434 of the 9,546 springs (5,112 from d, 1,322 edges); fusing the prism
//   in measured faster than a separate prism pass (24.9 vs 28.1 us per evaluation).
// * Offset runs: springs joining nodes i and i + d for a range of consecutive i (every spring of
//   the box lattice; none on the face, whose only candidates measured slower) are evaluated from a
//   structure-of-arrays copy of their nodes with contiguous loads: no gathers, transposes or
//   scatters per spring, a run's parameters in registers (only where there are at least 3 springs
//   per node copied in and out). On the 6,454-spring box lattice one RK2 step went 22.2 -> 17.7
//   us (1.25x), on the 99,992-spring one 400 -> 307 us (1.30x); measured in alternating runs
//   pinned to one CPU.
// * Fans: the remaining springs (the muscle layer, fascia -> bone, ~6.6 per fascia node) are
//   grouped four at a time around a shared node, whose position is loaded once and whose four
//   forces are summed before one update (2,676 springs on the face; ~3% faster per evaluation).
// * The rest (436 springs on the face) and any elements outside cells go through generic
//   kernels. Per pack of 4 (AVX2) or 8 (AVX-512, two nodes per zmm) springs the
//   difference vectors are transposed to structure-of-arrays for |r|, the biphasic law and the
//   division; each force is then the AoS difference times a broadcast factor, added at both ends.
//   The loop is software-pipelined (the next pack's sqrt/div issue before this pack's scatter):
//   without it ~40% of the samples sat on the sqrt/div results. Springs are reordered so no node
//   recurs within 16 springs (independent read-modify-writes in a pack; 8% faster than model
//   order). A node-ordered CSR gather of per-spring vectors instead of the scatter measured 6-15%
//   slower (more memory traffic, same additions); rsqrt + Newton instead of sqrt + div measured
//   slower here and no faster in the cells (the dividers are not the bottleneck, the instruction
//   count of gather/transpose/scatter is).
// * Volume gradients in closed form from relative positions: the centroid-fanned prism of
//   volume::prism as 12 cross products (no per-face Eigen temporaries), the tetrahedron as 3.
//   The element and cell math is written once (forces_kernels_internal.h) and compiled per
//   instruction set.
// * static_forces / eval_acceleration accumulate gravity, cells, springs, volumes and drives in f4
//   and write f (and a, with per-node mass and damping) in one pass that also clears f4.
// * double throughout: e = |r| - l must hold ~1e-12 relative (tests); float cannot.
// * Instruction set chosen once at run time (AVX-512F+VL, else AVX2+FMA, else the same layout in
//   scalar code), so the binary stays portable. Deterministic: fixed order. Results agree with the
//   reference to ~1e-15 relative; paths may differ from each other in the last bits.
// * Threads (models with >= ForceLayout::kParallelMinSprings springs): the layout is built as two
//   halves cut at the median x plus the terms across the cut. The halves run concurrently (each
//   with the drives on its nodes, into its own accumulator), thread 0 adds the cut after its half
//   (while the other half may still run), and the output pass splits the node range by half. No
//   reduction over threads, no atomics on data, and every node sums its terms in the same order on
//   1 or 2 threads: bit-identical results.
//
// Measured on the default face (2,256 nodes, 9,546 springs, 852 tets + 852 prisms, 201 drives),
// one core of the shared 2-core Zen 5 VM (~2 GHz, AVX-512 path), old and new interleaved in one
// process, 10th percentile of 3,000 calls each, in us: springs 43.2 (plain) / 41.6 (old two-pass)
// -> 16.5 including the x4/f4 copies (1.7 ns per spring); volume 107 (plain, centroid-fanned
// prisms) -> 10.1; forces + acceleration 158 -> 22.0; RK2 midpoint step 320 -> 50.0 (6.4x;
// 40,000 consecutive steps: 50.1 us = ~20,000 steps/s). AVX2 path 76.5 us per step, scalar 233.

// g++ 12 warns about its own _mm512_undefined_pd() inside the intrinsics headers (GCC PR 105593);
// with -march=native Eigen (via forces.h) includes them first, so the pragma spans both includes
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include "physface/sim/forces.h"

#include <immintrin.h>
#pragma GCC diagnostic pop

#include <algorithm>
#include <atomic>
#include <thread>
#include <cmath>
#include <cstdint>
#include <map>
#include <tuple>
#include <unordered_map>
#include <vector>

#include "sim/forces_internal.h"
#include "sim/volume_internal.h"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace physface {

namespace {

inline Vec3 at(const Real* x, Index n) { return Vec3(x[3 * n], x[3 * n + 1], x[3 * n + 2]); }
inline void add_at(Real* f, Index n, const Vec3& v) {
  f[3 * n] += v.x();
  f[3 * n + 1] += v.y();
  f[3 * n + 2] += v.z();
}

}  // namespace

void add_spring_forces(const FaceModel& model, const Real* __restrict x, Real* __restrict f) {
  const Index n = model.n_springs;
  const Index* __restrict si = model.spring_i.data();
  const Index* __restrict sj = model.spring_j.data();
  const Real* __restrict rest = model.spring_rest.data();
  const Real* __restrict alpha = model.spring_alpha.data();
  const Real* __restrict beta = model.spring_beta.data();
  const Real* __restrict knee = model.spring_knee.data();
  const bool paper = model.spring_law == SpringLaw::paper;
  for (Index k = 0; k < n; ++k) {
    const Index i = 3 * si[k], j = 3 * sj[k];
    const Real dx = x[j] - x[i], dy = x[j + 1] - x[i + 1], dz = x[j + 2] - x[i + 2];
    const Real len = std::sqrt(dx * dx + dy * dy + dz * dz);
    const Real e = len - rest[k];
    // eq. 3: alpha below the knee, beta above it (continuous or as printed)
    const Real over = e - knee[k];
    const Real tension = over <= 0 ? alpha[k] * e : (paper ? beta[k] * e : alpha[k] * knee[k] + beta[k] * over);
    // eq. 1: s_k = c_k e_k r_k / |r_k|; pulls i toward j when stretched
    const Real s = len > 0 ? tension / len : 0.0;
    const Real fx = s * dx, fy = s * dy, fz = s * dz;
    f[i] += fx;
    f[i + 1] += fy;
    f[i + 2] += fz;
    f[j] -= fx;
    f[j + 1] -= fy;
    f[j + 2] -= fz;
  }
}

// =====================================================================================================
// Layout (built once per model)
// =====================================================================================================

bool ForceLayout::matches(const FaceModel& model) const {
  return n_nodes >= 0 && n_nodes == model.n_nodes && n_springs == model.n_springs &&
         n_volumes == static_cast<Index>(model.volumes.size());
}

namespace {

// Greedy reordering: take items in their given order, but defer an item while one of its nodes was
// used by one of the last `window` items (looking at most `lookahead` items ahead). Independent
// updates in a pack keep the scatter's load-add-store chains short; the base order keeps locality.
template <class NodesOf>
std::vector<Index> window_order(Index n_items, Index n_nodes, NodesOf nodes_of, Index window, Index lookahead) {
  std::vector<Index> order;
  order.reserve(static_cast<std::size_t>(n_items));
  std::vector<Index> last_use(static_cast<std::size_t>(n_nodes), -(window + 1));
  std::vector<char> taken(static_cast<std::size_t>(n_items), 0);
  Index first = 0;
  for (Index pos = 0; pos < n_items; ++pos) {
    while (taken[first]) ++first;
    Index pick = first, seen = 0;
    for (Index c = first; c < n_items && seen < lookahead; ++c) {
      if (taken[c]) continue;
      ++seen;
      bool free = true;
      for (Index node : nodes_of(c)) free = free && pos - last_use[node] > window;
      if (free) {
        pick = c;
        break;
      }
    }
    taken[pick] = 1;
    for (Index node : nodes_of(pick)) last_use[node] = pos;
    order.push_back(pick);
  }
  return order;
}

// the nodes of one spring or element, for window_order
struct NodeSpan {
  const Index* b;
  const Index* e;
  const Index* begin() const { return b; }
  const Index* end() const { return e; }
};

Index padded(Index n) { return (n + ForceLayout::kBlock - 1) / ForceLayout::kBlock * ForceLayout::kBlock; }

// scale and 6 V0 of an element: the force is scale * (6V - 6V0) * grad(6V)
void element_terms(const VolumeElement& el, Real* scale, Real* rest6) {
  // a zero rest volume has no finite restoring force (the reference divides by it): left inert
  *scale = el.rest_volume != 0 ? -el.stiffness / (36.0 * std::abs(el.rest_volume)) : 0.0;
  *rest6 = 6.0 * el.rest_volume;
}

// cells (see ForceLayout): a tetrahedron, the prism sharing its first three nodes in order, and
// the six springs from the tetrahedron's fourth node to the six prism nodes
struct Cell {
  Index tet, prism;
  std::array<Index, 9> spring;  // d-a d-b d-c d-fa d-fb d-fc, then a-b b-c c-a (-1: none)
};

std::vector<Cell> find_cells(const FaceModel& m, std::vector<char>& spring_used, std::vector<char>& volume_used) {
  std::vector<Cell> cells;
  auto key = [](Index u, Index v) {
    return (static_cast<std::uint64_t>(std::min(u, v)) << 32) | static_cast<std::uint32_t>(std::max(u, v));
  };
  std::unordered_multimap<std::uint64_t, Index> springs;
  for (Index k = 0; k < m.n_springs; ++k) springs.emplace(key(m.spring_i[k], m.spring_j[k]), k);
  std::map<std::array<Index, 3>, std::vector<Index>> prisms;
  for (std::size_t e = 0; e < m.volumes.size(); ++e)
    if (m.volumes[e].n_nodes == 6) {
      const auto& nd = m.volumes[e].node;
      prisms[{nd[0], nd[1], nd[2]}].push_back(static_cast<Index>(e));
    }
  auto free_spring = [&](Index u, Index v) -> Index {
    const auto range = springs.equal_range(key(u, v));
    for (auto it = range.first; it != range.second; ++it)
      if (!spring_used[it->second]) return it->second;
    return -1;
  };
  for (std::size_t t = 0; t < m.volumes.size(); ++t) {
    const VolumeElement& tet = m.volumes[t];
    if (tet.n_nodes != 4 || volume_used[t]) continue;
    const auto it = prisms.find({tet.node[0], tet.node[1], tet.node[2]});
    if (it == prisms.end()) continue;
    for (Index p : it->second) {
      if (volume_used[p]) continue;
      const auto& pn = m.volumes[p].node;
      const Index d = tet.node[3];
      const Index ends[6] = {pn[0], pn[1], pn[2], pn[3], pn[4], pn[5]};
      Cell c{static_cast<Index>(t), p, {}};
      int found = 0;
      for (; found < 6; ++found) {
        c.spring[found] = free_spring(d, ends[found]);
        if (c.spring[found] < 0) break;
        spring_used[c.spring[found]] = 1;
      }
      if (found < 6) {  // not a cell: release what was taken
        for (int k = 0; k < found; ++k) spring_used[c.spring[k]] = 0;
        continue;
      }
      volume_used[t] = volume_used[p] = 1;
      // the triangle's edges, if still free (either direction: the force does not depend on it, the
      // kernel orients them a->b, b->c, c->a); one of rest length 0 stays in the generic lists, since
      // the kernel reads a zero rest length in an edge slot as "inert"
      for (int k = 0; k < 3; ++k) {
        c.spring[6 + k] = free_spring(pn[k], pn[(k + 1) % 3]);
        if (c.spring[6 + k] >= 0 && !(m.spring_rest[c.spring[6 + k]] > 0)) c.spring[6 + k] = -1;
        if (c.spring[6 + k] >= 0) spring_used[c.spring[6 + k]] = 1;
      }
      cells.push_back(c);
      break;
    }
  }
  return cells;
}

}  // namespace

namespace {

// Offset runs (see ForceLayout::runs): the unused springs grouped by d = j - i (i < j) and class,
// each group's i sorted and cut where two consecutive i lie more than kMaxGap apart; a piece
// becomes a run if it holds at least kMinSprings springs and fills at least kMinFill of its slots,
// and the runs are kept only if they hold kMinSpringsPerNode springs per node they touch (the
// others stay for the fans and the plain list). A second spring on the same (i, d) stays too.
void build_offset_runs(const FaceModel& m, const std::vector<std::uint32_t>& spring_class,
                       std::vector<char>& spring_used, ForceLayout& L) {
  constexpr Index kMaxGap = 8, kMinSprings = 16, kMinSpringsPerNode = 3, B = ForceLayout::kBlock;
  constexpr double kMinFill = 0.6;
  std::map<std::pair<Index, std::uint32_t>, std::vector<std::pair<Index, Index>>> by_offset;  // (d, class) -> (i, spring)
  for (Index k = 0; k < m.n_springs; ++k) {
    if (spring_used[k] || m.spring_i[k] == m.spring_j[k]) continue;
    const Index i = std::min(m.spring_i[k], m.spring_j[k]), j = std::max(m.spring_i[k], m.spring_j[k]);
    by_offset[{j - i, spring_class[k]}].emplace_back(i, k);
  }
  struct Piece {
    Index d;
    std::uint32_t cls;
    std::vector<std::pair<Index, Index>> springs;  // (i, spring), i ascending and distinct
  };
  std::vector<Piece> pieces;
  for (auto& [key, list] : by_offset) {
    std::sort(list.begin(), list.end());
    Piece cur{key.first, key.second, {}};
    auto close = [&] {
      const Index span = cur.springs.empty() ? 0 : cur.springs.back().first - cur.springs.front().first + 1;
      const Index slots = (span + B - 1) / B * B;
      if (static_cast<Index>(cur.springs.size()) >= kMinSprings &&
          static_cast<double>(cur.springs.size()) >= kMinFill * static_cast<double>(slots))
        pieces.push_back(cur);
      cur.springs.clear();
    };
    for (const auto& [i, k] : list) {
      if (!cur.springs.empty() && i == cur.springs.back().first) continue;  // a duplicate (i, d)
      if (!cur.springs.empty() && i - cur.springs.back().first > kMaxGap) close();
      cur.springs.emplace_back(i, k);
    }
    close();
  }
  if (pieces.empty()) return;
  Index lo = m.n_nodes, hi = 0;
  for (const Piece& p : pieces) {
    lo = std::min(lo, p.springs.front().first);
    hi = std::max(hi, p.springs.back().first + p.d + 1);
  }
  // worth it only with several springs per node copied in and out of the window: the box
  // lattice has 7.5; the face's fascia -> bone columns (1 per 2 nodes) measured 3-9% slower per
  // step in runs than in the fans, so they stay there
  std::vector<char> touched(static_cast<std::size_t>(hi - lo), 0);  // window nodes with a run spring's end
  {
    Index n_springs = 0, n_touched = 0;
    for (const Piece& p : pieces)
      for (const auto& ik : p.springs) {
        n_touched += !touched[ik.first - lo] + !touched[ik.first - lo + p.d];
        touched[ik.first - lo] = touched[ik.first - lo + p.d] = 1;
        ++n_springs;
      }
    if (n_springs < kMinSpringsPerNode * n_touched) return;
  }
  L.run_window_lo = lo;
  Index slots_total = 0;
  for (const Piece& p : pieces) {
    // the first slot rounded down to a whole pack of the window: the loads and stores of the
    // runs' first ends are then aligned (2-3% faster on the box lattice than splitting cache lines)
    const Index first = lo + (p.springs.front().first - lo) / B * B, span = p.springs.back().first - first + 1;
    ForceLayout::OffsetRun r{slots_total, (span + B - 1) / B * B, first - lo, p.d, p.cls};
    L.runs.push_back(r);
    slots_total += r.slots;
    L.run_window = std::max(L.run_window, r.lo + r.slots + r.d);
  }
  L.run_rest.assign(static_cast<std::size_t>(slots_total + B), 0.0);  // + one inert pack: the look-ahead
  L.run_on.assign(static_cast<std::size_t>(slots_total / B + 1), 0);
  for (std::size_t q = 0; q < pieces.size(); ++q) {
    const ForceLayout::OffsetRun& r = L.runs[q];
    for (const auto& [i, k] : pieces[q].springs) {
      const Index s = r.first_slot + (i - lo - r.lo);
      L.run_rest[s] = m.spring_rest[k];
      L.run_on[s / B] |= static_cast<std::uint8_t>(1u << (s % B));
      spring_used[k] = 1;
      ++L.run_springs;
    }
  }
  for (Index w = 0; w < hi - lo; ++w) {
    if (!touched[w]) continue;
    if (!L.run_nodes.empty() && L.run_nodes.back() == lo + w) ++L.run_nodes.back();
    else L.run_nodes.insert(L.run_nodes.end(), {lo + w, lo + w + 1});
  }
}

// The layout of the springs and elements not yet marked used (the others belong to another part),
// padding slots pointing at sink node `sink_node`.
ForceLayout build_layout(const FaceModel& m, std::vector<char> spring_used, std::vector<char> volume_used,
                         Index sink_node, bool offset_runs) {
  ForceLayout L;
  L.n_nodes = m.n_nodes;
  L.n_springs = m.n_springs;
  L.n_volumes = static_cast<Index>(m.volumes.size());
  L.prefetch_cells = m.n_nodes >= ForceLayout::kPrefetchMinNodes;
  const auto sink = static_cast<std::uint32_t>(4 * sink_node);
  auto off = [](Index node) { return static_cast<std::uint32_t>(4 * node); };

  // spring classes (class 0 inert): the cells hold one class per spring role, the fans and the
  // plain list a class id per slot (see ForceLayout). Knee ratios
  // equal to 1e-12 are one class (knee = strain_knee * rest, so the ratio of the stored values
  // scatters in the last bits); the kernels recompute knee = ratio * rest with the class's first
  // ratio. Looked up in a map: a model may give every spring its own parameters.
  std::vector<std::array<Real, 3>> classes{{0.0, 0.0, 0.0}};
  std::map<std::tuple<Real, Real, long long>, std::uint32_t> class_ids;
  auto class_of = [&](Index k) -> std::uint32_t {
    const Real rest = m.spring_rest[k];
    const Real ratio = rest > 0 ? m.spring_knee[k] / rest : 0.0;
    const auto [it, added] = class_ids.try_emplace({m.spring_alpha[k], m.spring_beta[k], std::llround(ratio * 1e12)},
                                                   static_cast<std::uint32_t>(classes.size()));
    if (added) classes.push_back({m.spring_alpha[k], m.spring_beta[k], ratio});
    return it->second;
  };
  // cells: those whose nine springs have the layout's class for each role (the first cell's); the
  // others give their springs and elements back to the generic lists
  std::vector<Cell> cells = find_cells(m, spring_used, volume_used);
  {
    std::array<std::uint32_t, 9> role{};
    std::array<bool, 9> role_set{};
    std::vector<Cell> kept;
    for (const Cell& c : cells) {
      bool fits = true;
      for (int k = 0; k < 9 && fits; ++k)
        if (c.spring[k] >= 0) {
          const std::uint32_t cls = class_of(c.spring[k]);
          if (!role_set[k]) role_set[k] = true, role[k] = cls;
          fits = role[k] == cls;
        }
      if (fits) {
        kept.push_back(c);
        continue;
      }
      for (Index sk : c.spring)
        if (sk >= 0) spring_used[sk] = 0;
      volume_used[c.tet] = volume_used[c.prism] = 0;
    }
    cells = std::move(kept);
    for (int k = 0; k < 9; ++k) {
      const auto& cl = classes[role_set[k] ? role[k] : 0];
      L.cell_alpha[k] = cl[0], L.cell_beta[k] = cl[1], L.cell_knee_ratio[k] = cl[2];
    }
  }
  {
    const auto n = static_cast<Index>(cells.size());
    const auto order = window_order(
        n, m.n_nodes,
        [&](Index c) {
          const auto& t = m.volumes[cells[c].tet].node;
          const auto& p = m.volumes[cells[c].prism].node;
          return std::array<Index, 7>{t[0], t[1], t[2], t[3], p[3], p[4], p[5]};
        },
        8, 32);
    constexpr Index B = ForceLayout::kBlock, R = ForceLayout::kCellRows;
    const Index slots = L.cell_slots = padded(n);
    L.cell_o.assign(static_cast<std::size_t>(7 * slots), sink);
    L.cell_param.assign(static_cast<std::size_t>(R * slots), 0.0);
    for (Index q = 0; q < n; ++q) {
      const Cell& c = cells[order[q]];
      const VolumeElement &t = m.volumes[c.tet], &p = m.volumes[c.prism];
      const Index nodes[7] = {t.node[0], t.node[1], t.node[2], t.node[3], p.node[3], p.node[4], p.node[5]};
      std::uint32_t* o = &L.cell_o[q / B * 7 * B + q % B];
      Real* row = &L.cell_param[q / B * R * B + q % B];  // row r at row[r * B]
      for (int a = 0; a < 7; ++a) o[a * B] = off(nodes[a]);
      for (int k = 0; k < 9; ++k) {
        const Index sk = c.spring[k];
        if (sk < 0) continue;  // an inert edge: its rest length stays 0
        row[k * B] = m.spring_rest[sk];
      }
      element_terms(t, &row[9 * B], &row[10 * B]);
      element_terms(p, &row[11 * B], &row[12 * B]);
    }
  }

  std::vector<std::uint32_t> spring_class(static_cast<std::size_t>(m.n_springs), 0);
  for (Index k = 0; k < m.n_springs; ++k)
    if (!spring_used[k]) spring_class[k] = class_of(k);
  L.n_classes = static_cast<Index>(classes.size());
  const std::size_t table = (classes.size() + 7) / 8 * 8;
  L.class_alpha.assign(table, 0.0), L.class_beta.assign(table, 0.0), L.class_knee_ratio.assign(table, 0.0);
  for (std::size_t c = 0; c < classes.size(); ++c)
    L.class_alpha[c] = classes[c][0], L.class_beta[c] = classes[c][1], L.class_knee_ratio[c] = classes[c][2];

  if (offset_runs) build_offset_runs(m, spring_class, spring_used, L);

  // fans of four springs around a shared node, taken greedily from the best-connected nodes; the
  // remainder (fewer than four per node) stays in the plain list
  {
    std::vector<std::vector<Index>> at_node(static_cast<std::size_t>(m.n_nodes));
    for (Index k = 0; k < m.n_springs; ++k) {
      if (spring_used[k]) continue;
      at_node[m.spring_i[k]].push_back(k);
      if (m.spring_j[k] != m.spring_i[k]) at_node[m.spring_j[k]].push_back(k);
    }
    struct Fan {
      Index center;
      std::array<Index, 4> spring;
    };
    std::vector<Fan> fans;
    for (bool changed = true; changed;) {
      changed = false;
      std::vector<Index> nodes(static_cast<std::size_t>(m.n_nodes));
      std::vector<Index> free_count(static_cast<std::size_t>(m.n_nodes), 0);
      for (Index v = 0; v < m.n_nodes; ++v) {
        nodes[v] = v;
        for (Index k : at_node[v]) free_count[v] += !spring_used[k];
      }
      std::stable_sort(nodes.begin(), nodes.end(), [&](Index a, Index b) { return free_count[a] > free_count[b]; });
      for (Index v : nodes) {
        std::vector<Index> mine;
        for (Index k : at_node[v])
          if (!spring_used[k]) mine.push_back(k);
        for (std::size_t g = 0; g + 4 <= mine.size(); g += 4) {
          Fan fan{v, {mine[g], mine[g + 1], mine[g + 2], mine[g + 3]}};
          for (Index k : fan.spring) spring_used[k] = 1;
          fans.push_back(fan);
          changed = true;
        }
      }
    }
    const auto ng = static_cast<Index>(fans.size());
    const auto order = window_order(
        ng, m.n_nodes,
        [&](Index g) {
          const Fan& f = fans[g];
          std::array<Index, 5> nd{f.center};
          for (int k = 0; k < 4; ++k) {
            const Index sk = f.spring[k];
            nd[k + 1] = m.spring_i[sk] == f.center ? m.spring_j[sk] : m.spring_i[sk];
          }
          return nd;
        },
        4, 32);
    L.fan_slots = padded(4 * ng);
    const Index alloc = L.fan_slots + ForceLayout::kBlock;
    L.fan_oi.assign(alloc / 4, sink);
    L.fan_oj.assign(alloc, sink);
    L.fan_rest.assign(alloc, 0.0);
    L.fan_class.assign(alloc, 0);
    for (Index g = 0; g < ng; ++g) {
      const Fan& f = fans[order[g]];
      L.fan_oi[g] = off(f.center);
      for (int k = 0; k < 4; ++k) {
        const Index sk = f.spring[k], q = 4 * g + k;
        L.fan_oj[q] = off(m.spring_i[sk] == f.center ? m.spring_j[sk] : m.spring_i[sk]);
        L.fan_rest[q] = m.spring_rest[sk], L.fan_class[q] = spring_class[sk];
      }
    }
  }

  // the other springs
  std::vector<Index> rest_springs;
  for (Index k = 0; k < m.n_springs; ++k)
    if (!spring_used[k]) rest_springs.push_back(k);
  const auto ns = static_cast<Index>(rest_springs.size());
  const auto spring_order = window_order(
      ns, m.n_nodes,
      [&](Index q) { return std::array<Index, 2>{m.spring_i[rest_springs[q]], m.spring_j[rest_springs[q]]}; }, 16,
      64);  // (the window spans two AVX-512 packs of springs)
  L.spring_slots = padded(ns);
  const Index alloc = L.spring_slots + ForceLayout::kBlock;  // + one inert pack for the look-ahead
  L.spring_oi.assign(alloc, sink);
  L.spring_oj.assign(alloc, sink);
  L.spring_rest.assign(alloc, 0.0);
  L.spring_class.assign(alloc, 0);
  for (Index q = 0; q < ns; ++q) {
    const Index k = rest_springs[spring_order[q]];
    L.spring_oi[q] = off(m.spring_i[k]);
    L.spring_oj[q] = off(m.spring_j[k]);
    L.spring_rest[q] = m.spring_rest[k];
    L.spring_class[q] = spring_class[k];
  }

  // the other volume elements, by kind
  for (int kind : {4, 6}) {
    std::vector<Index> ids;
    for (std::size_t e = 0; e < m.volumes.size(); ++e)
      if (m.volumes[e].n_nodes == kind && !volume_used[e]) ids.push_back(static_cast<Index>(e));
    const auto n = static_cast<Index>(ids.size());
    const auto order = window_order(
        n, m.n_nodes,
        [&](Index c) {
          const auto& nd = m.volumes[ids[c]].node;
          return NodeSpan{nd.data(), nd.data() + kind};
        },
        8, 32);
    const Index slots = padded(n);
    AlignedVector<std::uint32_t> o(static_cast<std::size_t>(kind * slots), sink);
    AlignedVector<Real> scale(slots, 0.0), rest6(slots, 0.0);
    for (Index q = 0; q < n; ++q) {
      const VolumeElement& el = m.volumes[ids[order[q]]];
      for (int a = 0; a < kind; ++a) o[a * slots + q] = off(el.node[a]);
      element_terms(el, &scale[q], &rest6[q]);
    }
    if (kind == 4) {
      L.tet_slots = slots, L.tet_o = std::move(o);
      L.tet_scale = std::move(scale), L.tet_rest6 = std::move(rest6);
    } else {
      L.prism_slots = slots, L.prism_o = std::move(o);
      L.prism_scale = std::move(scale), L.prism_rest6 = std::move(rest6);
    }
  }
  return L;
}

}  // namespace

void build_force_layout(FaceModel& m, bool offset_runs) {
  const auto n_springs = static_cast<std::size_t>(m.n_springs);
  if (m.n_springs < ForceLayout::kParallelMinSprings) {
    m.force_layout =
        build_layout(m, std::vector<char>(n_springs, 0), std::vector<char>(m.volumes.size(), 0), m.n_nodes, offset_runs);
    return;
  }
  // two halves at the median of the rest lattice along one axis (ties by node id), and the terms
  // across the cut. The axis is the one whose halves are most contiguous in node order (fewest
  // switches between the halves along the ids): each thread's nodes then fill whole cache lines
  // (the box lattice's ids run x fastest, so it is cut in z; the refined face is numbered by side
  // of the median x, see reorder_for_locality)
  auto halves_along = [&](int axis) {
    std::vector<Index> by(static_cast<std::size_t>(m.n_nodes));
    for (Index v = 0; v < m.n_nodes; ++v) by[v] = v;
    const auto mid = by.begin() + m.n_nodes / 2;
    std::nth_element(by.begin(), mid, by.end(), [&](Index a, Index b) {
      return m.node_rest(axis, a) < m.node_rest(axis, b) || (m.node_rest(axis, a) == m.node_rest(axis, b) && a < b);
    });
    std::vector<char> h(static_cast<std::size_t>(m.n_nodes), 0);
    for (auto it = mid; it != by.end(); ++it) h[*it] = 1;
    return h;
  };
  auto switches = [&](const std::vector<char>& h) {
    Index n = 0;
    for (Index v = 1; v < m.n_nodes; ++v) n += h[v] != h[v - 1];
    return n;
  };
  std::vector<char> half = halves_along(0);
  for (int axis : {1, 2}) {
    std::vector<char> h = halves_along(axis);
    if (switches(h) < switches(half)) half = std::move(h);
  }
  // part of a term: 0 or 1 if all its nodes lie in that half, else 2 (across the cut); a block of
  // 4 nodes is "late" if it holds a node of a term across the cut or nodes of both halves (its
  // output then needs both halves' accumulators)
  std::vector<char> spring_part(n_springs), volume_part(m.volumes.size());
  std::vector<char> late_block(static_cast<std::size_t>((m.n_nodes + 3) / 4), 0);
  for (Index k = 0; k < m.n_springs; ++k) {
    spring_part[k] = half[m.spring_i[k]] == half[m.spring_j[k]] ? half[m.spring_i[k]] : 2;
    if (spring_part[k] == 2) late_block[m.spring_i[k] / 4] = late_block[m.spring_j[k] / 4] = 1;
  }
  for (std::size_t e = 0; e < m.volumes.size(); ++e) {
    const VolumeElement& el = m.volumes[e];
    char p = half[el.node[0]];
    for (int a = 1; a < el.n_nodes; ++a)
      if (half[el.node[a]] != p) p = 2;
    volume_part[e] = p;
    if (p == 2)
      for (int a = 0; a < el.n_nodes; ++a) late_block[el.node[a] / 4] = 1;
  }
  for (Index v = 0; v < m.n_nodes; ++v)
    if (half[v] != half[v / 4 * 4]) late_block[v / 4] = 1;
  ForceLayout top;
  auto add_run = [](std::vector<Index>& runs, Index lo, Index hi) {
    if (!runs.empty() && runs.back() == lo) runs.back() = hi;
    else runs.insert(runs.end(), {lo, hi});
  };
  for (Index v = 0; v < m.n_nodes; ++v) add_run(top.half_nodes[static_cast<int>(half[v])], v, v + 1);
  top.node_half.assign(half.begin(), half.end());
  // blocks of 4 nodes, owned by the half of their first node: the SIMD output pass then groups the
  // nodes as on one thread (a node's bits must not depend on the thread count)
  for (Index v = 0; v < m.n_nodes; v += 4) {
    const int h = half[v];
    add_run(late_block[v / 4] ? top.half_late[h] : top.half_early[h], v, std::min(v + 4, m.n_nodes));
  }
  top.n_nodes = m.n_nodes;
  top.n_springs = m.n_springs;
  top.n_volumes = static_cast<Index>(m.volumes.size());
  for (char p = 0; p < 3; ++p) {
    std::vector<char> spring_used(n_springs), volume_used(m.volumes.size());
    for (std::size_t k = 0; k < n_springs; ++k) spring_used[k] = spring_part[k] != p;
    for (std::size_t e = 0; e < m.volumes.size(); ++e) volume_used[e] = volume_part[e] != p;
    top.parts.push_back(build_layout(m, std::move(spring_used), std::move(volume_used),
                                     p == 2 ? m.n_nodes : m.n_nodes + 1 + p, offset_runs));
  }
  m.force_layout = std::move(top);
}

namespace {
// one offset-run buffer per layout (the whole one, or parts 0, 1, 2), empty where it has no runs
void size_run_buffers(ForceBuffers& b, const FaceModel& m) {
  const ForceLayout& top = m.force_layout;
  const std::size_t n = top.parts.empty() ? 1 : top.parts.size();
  if (b.run_soa.size() < n) b.run_soa.resize(n);
  for (std::size_t p = 0; p < n; ++p) {
    const auto size = static_cast<std::size_t>((top.parts.empty() ? top : top.parts[p]).run_buffer_size());
    if (b.run_soa[p].size() < size) b.run_soa[p].assign(size, 0.0);
  }
}
// room for the drive lists of each half (ForceBuffers::half_drives), so that no step allocates
void size_half_drives(ForceBuffers& b, const FaceModel& m) {
  if (m.force_layout.parts.empty()) return;
  for (auto& list : b.half_drives) list.reserve(m.drives.size());
}
}  // namespace

ForceBuffers make_force_buffers(const FaceModel& model) {
  ForceBuffers b;
  const auto size = static_cast<std::size_t>(4 * (model.n_nodes + model.force_layout.n_sinks()));
  b.x4.assign(size, 0.0);
  b.f4.assign(size, 0.0);
  if (!model.force_layout.parts.empty()) b.f4_second.assign(size, 0.0);
  size_run_buffers(b, model);
  size_half_drives(b, model);
  return b;
}

// =====================================================================================================
// Kernels, one namespace per instruction set, all over the same layout. Each provides:
//   springs<paper>(L, x4, f4)          the plain spring list into f4 (both ends)
//   fans<paper>(L, x4, f4)             the fans of four springs around a shared node
//   cell_kernel<paper, parts, prefetch>, tet_kernel, prism_kernel   from forces_kernels_internal.h
//   copy_in(x, x4, n)                   xyz-interleaved positions -> AoS4 (sink node zeroed)
//   drives(...)                         muscle drive springs into f4
//   copy_out(f4, f, n, add)             AoS4 -> xyz-interleaved, assigned or added; clears f4[0, 4n)
//   accel_out(...)                      f = f4 and a = (f - gamma v) / m in one pass; clears f4[0, 4n)
//   rk2_first(...), rk2_second(...)     the RK2 midpoint updates fused into that pass (f4 + f4b)
// (the sink nodes after the n real ones are cleared by the callers: node ranges can run in parallel)
// =====================================================================================================

namespace {

#define PHYSFACE_KERNEL_INLINE inline __attribute__((always_inline))
#define PHYSFACE_KERNEL_INLINE_LAMBDA __attribute__((always_inline))

// ---------------------------------------------------------------- portable scalar code, same layout
namespace k_scalar {

constexpr int W = 1;
using P = double;
inline P load(const Real* p) { return *p; }
inline P fmadd(P a, P b, P c) { return a * b + c; }
inline P fmsub(P a, P b, P c) { return a * b - c; }
inline P fnmadd(P a, P b, P c) { return c - a * b; }
inline P max(P a, P b) { return std::max(a, b); }
inline P select_pos(P c, P a, P b) { return c > 0 ? a : b; }
inline P rsqrt(P a) { return 1.0 / std::sqrt(a); }
struct V3 {
  P x, y, z;
};
struct Nodes {
  P x, y, z;
};
PHYSFACE_KERNEL_INLINE Nodes load_nodes(const Real* x4, const std::uint32_t* o) {
  return {x4[o[0]], x4[o[0] + 1], x4[o[0] + 2]};
}
PHYSFACE_KERNEL_INLINE V3 rel(const Real* x4, const std::uint32_t* o, const Nodes& b) {
  return {x4[o[0]] - b.x, x4[o[0] + 1] - b.y, x4[o[0] + 2] - b.z};
}
PHYSFACE_KERNEL_INLINE void scatter_add(Real* f4, const V3& g, const std::uint32_t* o) {
  f4[o[0]] += g.x;
  f4[o[0] + 1] += g.y;
  f4[o[0] + 2] += g.z;
}
inline P loadu(const Real* p) { return *p; }
inline P only_on(const std::uint8_t* on, Index s, P f) { return (on[s / 8] >> (s % 8)) & 1 ? f : 0.0; }
inline void storeu(Real* p, P a) { *p = a; }
PHYSFACE_KERNEL_INLINE V3 soa_nodes(const Real* x4, Index v) { return {x4[4 * v], x4[4 * v + 1], x4[4 * v + 2]}; }

#include "sim/forces_kernels_internal.h"

template <bool Paper>
void springs(const ForceLayout& L, const Real* __restrict x4, Real* __restrict f4) {
  for (Index q = 0; q < L.spring_slots; ++q) {
    const std::uint32_t i = L.spring_oi[q], j = L.spring_oj[q];
    const Real dx = x4[j] - x4[i], dy = x4[j + 1] - x4[i + 1], dz = x4[j + 2] - x4[i + 2];
    const Real len = std::sqrt(dx * dx + dy * dy + dz * dz);
    const std::uint32_t c = L.spring_class[q];
    const Real alpha = L.class_alpha[c], beta = L.class_beta[c], knee = L.class_knee_ratio[c] * L.spring_rest[q];
    const Real e = len - L.spring_rest[q], over = e - knee;
    const Real high = Paper ? beta * e : alpha * knee + beta * over;
    const Real t = over > 0 ? high : alpha * e;
    // coincident ends have d = 0, so the huge quotient still gives a zero force (as the reference)
    const Real s = t / std::max(len, Real(1e-300));
    f4[i] += s * dx, f4[i + 1] += s * dy, f4[i + 2] += s * dz;
    f4[j] -= s * dx, f4[j + 1] -= s * dy, f4[j + 2] -= s * dz;
  }
}

template <bool Paper>
void fans(const ForceLayout& L, const Real* __restrict x4, Real* __restrict f4) {
  for (Index q = 0; q < L.fan_slots; ++q) {
    const std::uint32_t i = L.fan_oi[q / 4], j = L.fan_oj[q];
    const Real dx = x4[j] - x4[i], dy = x4[j + 1] - x4[i + 1], dz = x4[j + 2] - x4[i + 2];
    const Real len = std::sqrt(dx * dx + dy * dy + dz * dz);
    const std::uint32_t c = L.fan_class[q];
    const Real alpha = L.class_alpha[c], beta = L.class_beta[c], knee = L.class_knee_ratio[c] * L.fan_rest[q];
    const Real e = len - L.fan_rest[q], over = e - knee;
    const Real high = Paper ? beta * e : alpha * knee + beta * over;
    const Real s = (over > 0 ? high : alpha * e) / std::max(len, Real(1e-300));
    f4[i] += s * dx, f4[i + 1] += s * dy, f4[i + 2] += s * dz;
    f4[j] -= s * dx, f4[j + 1] -= s * dy, f4[j + 2] -= s * dz;
  }
}

void copy_in(const Real* __restrict x, Real* __restrict x4, Index n) {
  for (Index v = 0; v < n; ++v) {
    x4[4 * v] = x[3 * v], x4[4 * v + 1] = x[3 * v + 1], x4[4 * v + 2] = x[3 * v + 2], x4[4 * v + 3] = 0;
  }
  std::fill(x4 + 4 * n, x4 + 4 * n + 4, 0.0);
}

// muscle drives f = k (target - x) into f4 (targets xyz-interleaved, one per drive)
void drives(const std::vector<DriveNode>& dn, const Real* __restrict target, const Real* __restrict x4,
            Real* __restrict f4, const std::uint32_t* only, Index n_only) {
  const Index nd = only ? n_only : static_cast<Index>(dn.size());
  for (Index k = 0; k < nd; ++k) {
    const Index d = only ? static_cast<Index>(only[k]) : k, i = 4 * dn[d].node;
    for (int c = 0; c < 3; ++c) f4[i + c] += dn[d].stiffness * (target[3 * d + c] - x4[i + c]);
  }
}

// AoS4 -> xyz-interleaved (assigned or added); f4 is left all zero (see ForceBuffers)
void copy_out(Real* __restrict f4, Real* __restrict f, Index n, bool add) {
  for (Index v = 0; v < n; ++v)
    for (int c = 0; c < 3; ++c) f[3 * v + c] = add ? f[3 * v + c] + f4[4 * v + c] : f4[4 * v + c];
  std::fill(f4, f4 + 4 * n, 0.0);
}

// f = f4 and a = w (f - gamma v) per coordinate; f4 is left all zero
void accel_out(const Real* __restrict inv_m, const Real* __restrict gamma, Real* __restrict f4,
               const Real* __restrict v, Real* __restrict f, Real* __restrict a, Index n) {
  for (Index k = 0; k < n; ++k)
    for (int c = 0; c < 3; ++c) {
      const Index i = 3 * k + c;
      f[i] = f4[4 * k + c];
      a[i] = inv_m[k] * (f[i] - gamma[k] * v[i]);
    }
  std::fill(f4, f4 + 4 * n, 0.0);
}

// The RK2 midpoint updates fused into the output passes (see detail::rk2_midpoint_fused), the
// force being f4 (+ f4b, the second half's accumulator of a partitioned model, when not null):
// first half  a0 = w (f - gamma v), x1 = x + hh v into x4 (the next evaluation's input), v1 = v + hh a0;
// second half a1 = w (f - gamma v1), x += h v1, v += h a1. f4 and f4b are left all zero.
void rk2_first(const Real* __restrict inv_m, const Real* __restrict gamma,
                                         Real* __restrict f4, Real* __restrict f4b, const Real* __restrict x,
                                         const Real* __restrict v, Real* __restrict x4, Real* __restrict v1, Real hh,
                                         Index n) {
  for (Index k = 0; k < n; ++k) {
    for (int c = 0; c < 3; ++c) {
      const Index i = 3 * k + c;
      const Real f = f4b ? f4[4 * k + c] + f4b[4 * k + c] : f4[4 * k + c];
      const Real a = inv_m[k] * (f - gamma[k] * v[i]);
      x4[4 * k + c] = x[i] + hh * v[i];
      v1[i] = v[i] + hh * a;
    }
    x4[4 * k + 3] = 0;
  }
  std::fill(f4, f4 + 4 * n, 0.0);
  if (f4b) std::fill(f4b, f4b + 4 * n, 0.0);
}
void rk2_second(const Real* __restrict inv_m, const Real* __restrict gamma, Real* __restrict f4, Real* __restrict f4b,
                const Real* __restrict v1, Real* __restrict x, Real* __restrict v, Real h, Index n) {
  for (Index k = 0; k < n; ++k)
    for (int c = 0; c < 3; ++c) {
      const Index i = 3 * k + c;
      const Real f = f4b ? f4[4 * k + c] + f4b[4 * k + c] : f4[4 * k + c];
      const Real a = inv_m[k] * (f - gamma[k] * v1[i]);
      x[i] += h * v1[i];
      v[i] += h * a;
    }
  std::fill(f4, f4 + 4 * n, 0.0);
  if (f4b) std::fill(f4b, f4b + 4 * n, 0.0);
}

}  // namespace k_scalar

// ---------------------------------------------------------------- AVX2 + FMA, 4 doubles per pack
// clang (the fuzz build) has no GCC target pragma; its attribute form does the same
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2,fma"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx2,fma")
#endif
namespace k_avx2 {

constexpr int W = 4;
struct P {
  __m256d v;
  P() = default;
  P(__m256d a) : v(a) {}
  P(double a) : v(_mm256_set1_pd(a)) {}
};
inline P operator+(P a, P b) { return _mm256_add_pd(a.v, b.v); }
inline P operator-(P a, P b) { return _mm256_sub_pd(a.v, b.v); }
inline P operator*(P a, P b) { return _mm256_mul_pd(a.v, b.v); }
inline P load(const Real* p) { return _mm256_load_pd(p); }
inline P fmadd(P a, P b, P c) { return _mm256_fmadd_pd(a.v, b.v, c.v); }
inline P fmsub(P a, P b, P c) { return _mm256_fmsub_pd(a.v, b.v, c.v); }
inline P fnmadd(P a, P b, P c) { return _mm256_fnmadd_pd(a.v, b.v, c.v); }
inline P operator/(P a, P b) { return _mm256_div_pd(a.v, b.v); }
inline P sqrt(P a) { return _mm256_sqrt_pd(a.v); }
inline P rsqrt(P a) { return _mm256_div_pd(_mm256_set1_pd(1.0), _mm256_sqrt_pd(a.v)); }
inline P max(P a, P b) { return _mm256_max_pd(a.v, b.v); }
inline P select_pos(P c, P a, P b) {
  return _mm256_blendv_pd(b.v, a.v, _mm256_cmp_pd(c.v, _mm256_setzero_pd(), _CMP_GT_OQ));
}
struct V3 {
  P x, y, z;
};
struct Nodes {
  __m256d n[4];
};
PHYSFACE_KERNEL_INLINE Nodes load_nodes(const Real* x4, const std::uint32_t* o) {
  return {{_mm256_load_pd(x4 + o[0]), _mm256_load_pd(x4 + o[1]), _mm256_load_pd(x4 + o[2]), _mm256_load_pd(x4 + o[3])}};
}
// four AoS4 vectors (x, y, z, w) -> x, y, z packs
PHYSFACE_KERNEL_INLINE V3 to_soa(__m256d d0, __m256d d1, __m256d d2, __m256d d3) {
  const __m256d t0 = _mm256_unpacklo_pd(d0, d1), t1 = _mm256_unpackhi_pd(d0, d1);
  const __m256d t2 = _mm256_unpacklo_pd(d2, d3), t3 = _mm256_unpackhi_pd(d2, d3);
  return {_mm256_permute2f128_pd(t0, t2, 0x20), _mm256_permute2f128_pd(t1, t3, 0x20),
          _mm256_permute2f128_pd(t0, t2, 0x31)};
}
PHYSFACE_KERNEL_INLINE V3 rel(const Real* x4, const std::uint32_t* o, const Nodes& b) {
  return to_soa(_mm256_sub_pd(_mm256_load_pd(x4 + o[0]), b.n[0]), _mm256_sub_pd(_mm256_load_pd(x4 + o[1]), b.n[1]),
                _mm256_sub_pd(_mm256_load_pd(x4 + o[2]), b.n[2]), _mm256_sub_pd(_mm256_load_pd(x4 + o[3]), b.n[3]));
}
// alpha, beta and knee of four slots from their class ids (see ForceLayout::class_alpha)
PHYSFACE_KERNEL_INLINE void class_params(const ForceLayout& L, const std::uint32_t* cls, P rest, P& alpha, P& beta,
                                         P& knee) {
  const __m128i c = _mm_load_si128(reinterpret_cast<const __m128i*>(cls));
  alpha = _mm256_i32gather_pd(L.class_alpha.data(), c, 8);
  beta = _mm256_i32gather_pd(L.class_beta.data(), c, 8);
  knee = _mm256_mul_pd(_mm256_i32gather_pd(L.class_knee_ratio.data(), c, 8), rest.v);
}
PHYSFACE_KERNEL_INLINE void add4(Real* p, __m256d v) { _mm256_store_pd(p, _mm256_add_pd(_mm256_load_pd(p), v)); }
PHYSFACE_KERNEL_INLINE void scatter_add(Real* f4, const V3& g, const std::uint32_t* o) {
  const __m256d z = _mm256_setzero_pd();
  const __m256d t0 = _mm256_unpacklo_pd(g.x.v, g.y.v), t1 = _mm256_unpackhi_pd(g.x.v, g.y.v);
  const __m256d t2 = _mm256_unpacklo_pd(g.z.v, z), t3 = _mm256_unpackhi_pd(g.z.v, z);
  add4(f4 + o[0], _mm256_permute2f128_pd(t0, t2, 0x20));
  add4(f4 + o[1], _mm256_permute2f128_pd(t1, t3, 0x20));
  add4(f4 + o[2], _mm256_permute2f128_pd(t0, t2, 0x31));
  add4(f4 + o[3], _mm256_permute2f128_pd(t1, t3, 0x31));
}
inline P loadu(const Real* p) { return _mm256_loadu_pd(p); }
// the four slots' bits as a lane mask (bit k set -> lane k all ones), ANDed with f
inline P only_on(const std::uint8_t* on, Index s, P f) {
  const __m256i bit = _mm256_set_epi64x(8, 4, 2, 1);
  const __m256i m = _mm256_set1_epi64x((on[s / 8] >> (s % 8)) & 15);
  return _mm256_and_pd(f.v, _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(m, bit), bit)));
}
inline void storeu(Real* p, P a) { _mm256_storeu_pd(p, a.v); }
PHYSFACE_KERNEL_INLINE V3 soa_nodes(const Real* x4, Index v) {
  const Real* p = x4 + 4 * v;
  return to_soa(_mm256_load_pd(p), _mm256_load_pd(p + 4), _mm256_load_pd(p + 8), _mm256_load_pd(p + 12));
}

#include "sim/forces_kernels_internal.h"

// one pack of springs: AoS differences and the factor s = tension / length of each
struct SpringPack {
  __m256d d[4];
  __m256d s;
};

template <bool Paper>
PHYSFACE_KERNEL_INLINE SpringPack spring_pack(const ForceLayout& L, const Real* __restrict x4, Index q) {
  const std::uint32_t* __restrict oi = L.spring_oi.data() + q;
  const std::uint32_t* __restrict oj = L.spring_oj.data() + q;
  SpringPack p;
  for (int k = 0; k < 4; ++k) p.d[k] = _mm256_sub_pd(_mm256_load_pd(x4 + oj[k]), _mm256_load_pd(x4 + oi[k]));
  const V3 d = to_soa(p.d[0], p.d[1], p.d[2], p.d[3]);
  const __m256d len = _mm256_sqrt_pd(dot(d, d).v);
  P ap, bp, kp;
  const P rest = load(L.spring_rest.data() + q);
  class_params(L, L.spring_class.data() + q, rest, ap, bp, kp);
  const __m256d a = ap.v, b = bp.v, k = kp.v;
  const __m256d e = _mm256_sub_pd(len, rest.v), over = _mm256_sub_pd(e, k);
  const __m256d high = Paper ? _mm256_mul_pd(b, e) : _mm256_fmadd_pd(b, over, _mm256_mul_pd(a, k));
  const __m256d t = _mm256_blendv_pd(_mm256_mul_pd(a, e), high, _mm256_cmp_pd(over, _mm256_setzero_pd(), _CMP_GT_OQ));
  // coincident ends have d = 0, so the huge quotient still gives a zero force (as the reference)
  p.s = _mm256_div_pd(t, _mm256_max_pd(len, _mm256_set1_pd(1e-300)));
  return p;
}

// Software-pipelined: the next pack's square roots and divisions are issued before this pack's
// scatter, which hides their latency (measured as the main stall otherwise). The layout holds
// one inert pack past spring_slots for the last look-ahead.
template <bool Paper>
void springs(const ForceLayout& L, const Real* __restrict x4, Real* __restrict f4) {
  const std::uint32_t* __restrict oi = L.spring_oi.data();
  const std::uint32_t* __restrict oj = L.spring_oj.data();
  const __m256d zero = _mm256_setzero_pd();
  SpringPack cur = spring_pack<Paper>(L, x4, 0);
  for (Index q = 0; q < L.spring_slots; q += 4) {
    const SpringPack next = spring_pack<Paper>(L, x4, q + 4);
    // each spring's force is its own AoS difference times its factor: no transpose back
    const __m256d F0 = _mm256_mul_pd(cur.d[0], _mm256_permute4x64_pd(cur.s, 0x00));
    const __m256d F1 = _mm256_mul_pd(cur.d[1], _mm256_permute4x64_pd(cur.s, 0x55));
    const __m256d F2 = _mm256_mul_pd(cur.d[2], _mm256_permute4x64_pd(cur.s, 0xAA));
    const __m256d F3 = _mm256_mul_pd(cur.d[3], _mm256_permute4x64_pd(cur.s, 0xFF));
    add4(f4 + oi[q], F0);
    add4(f4 + oj[q], _mm256_sub_pd(zero, F0));
    add4(f4 + oi[q + 1], F1);
    add4(f4 + oj[q + 1], _mm256_sub_pd(zero, F1));
    add4(f4 + oi[q + 2], F2);
    add4(f4 + oj[q + 2], _mm256_sub_pd(zero, F2));
    add4(f4 + oi[q + 3], F3);
    add4(f4 + oj[q + 3], _mm256_sub_pd(zero, F3));
    cur = next;
  }
}

// fans: one group of four springs around oi per pack; the shared end's four forces are summed
// before its one update
template <bool Paper>
PHYSFACE_KERNEL_INLINE SpringPack fan_pack(const ForceLayout& L, const Real* __restrict x4, Index q) {
  const std::uint32_t* __restrict oj = L.fan_oj.data() + q;
  const __m256d xi = _mm256_load_pd(x4 + L.fan_oi[q / 4]);
  SpringPack p;
  for (int k = 0; k < 4; ++k) p.d[k] = _mm256_sub_pd(_mm256_load_pd(x4 + oj[k]), xi);
  const V3 d = to_soa(p.d[0], p.d[1], p.d[2], p.d[3]);
  P alpha, beta, knee;
  const P rest = load(L.fan_rest.data() + q);
  class_params(L, L.fan_class.data() + q, rest, alpha, beta, knee);
  p.s = spring_factor<Paper>(d, rest, alpha, beta, knee).v;
  return p;
}

template <bool Paper>
void fans(const ForceLayout& L, const Real* __restrict x4, Real* __restrict f4) {
  const std::uint32_t* __restrict oj = L.fan_oj.data();
  const __m256d zero = _mm256_setzero_pd();
  SpringPack cur = fan_pack<Paper>(L, x4, 0);
  for (Index q = 0; q < L.fan_slots; q += 4) {
    const SpringPack next = fan_pack<Paper>(L, x4, q + 4);
    const __m256d F0 = _mm256_mul_pd(cur.d[0], _mm256_permute4x64_pd(cur.s, 0x00));
    const __m256d F1 = _mm256_mul_pd(cur.d[1], _mm256_permute4x64_pd(cur.s, 0x55));
    const __m256d F2 = _mm256_mul_pd(cur.d[2], _mm256_permute4x64_pd(cur.s, 0xAA));
    const __m256d F3 = _mm256_mul_pd(cur.d[3], _mm256_permute4x64_pd(cur.s, 0xFF));
    add4(f4 + L.fan_oi[q / 4], _mm256_add_pd(_mm256_add_pd(F0, F1), _mm256_add_pd(F2, F3)));
    add4(f4 + oj[q], _mm256_sub_pd(zero, F0));
    add4(f4 + oj[q + 1], _mm256_sub_pd(zero, F1));
    add4(f4 + oj[q + 2], _mm256_sub_pd(zero, F2));
    add4(f4 + oj[q + 3], _mm256_sub_pd(zero, F3));
    cur = next;
  }
}

// xyz-interleaved -> AoS4; the last node separately so no load reads past x
void copy_in(const Real* __restrict x, Real* __restrict x4, Index n) {
  const __m256d zero = _mm256_setzero_pd();
  for (Index v = 0; v + 1 < n; ++v) _mm256_store_pd(x4 + 4 * v, _mm256_blend_pd(_mm256_loadu_pd(x + 3 * v), zero, 8));
  if (n > 0) {
    for (int c = 0; c < 3; ++c) x4[4 * n - 4 + c] = x[3 * n - 3 + c];
    x4[4 * n - 1] = 0;
  }
  _mm256_store_pd(x4 + 4 * n, zero);
}

// four AoS4 nodes -> twelve xyz-interleaved doubles
PHYSFACE_KERNEL_INLINE void aos4_to_xyz(__m256d v0, __m256d v1, __m256d v2, __m256d v3, __m256d* o) {
  o[0] = _mm256_blend_pd(v0, _mm256_permute4x64_pd(v1, 0x00), 8);                                     // x0 y0 z0 x1
  o[1] = _mm256_blend_pd(_mm256_permute4x64_pd(v1, 0x09), _mm256_permute2f128_pd(v1, v2, 0x21), 0xC);  // y1 z1 x2 y2
  o[2] = _mm256_blend_pd(_mm256_permute4x64_pd(v3, 0x90), _mm256_permute4x64_pd(v2, 0x02), 1);         // z2 x3 y3 z3
}

void drives(const std::vector<DriveNode>& dn, const Real* __restrict target, const Real* __restrict x4,
            Real* __restrict f4, const std::uint32_t* only, Index n_only) {
  const __m256i xyz = _mm256_set_epi64x(0, -1, -1, -1);  // masked loads: the last target has no 4th double
  const Index nd = only ? n_only : static_cast<Index>(dn.size());
  for (Index k = 0; k < nd; ++k) {
    const Index d = only ? static_cast<Index>(only[k]) : k;
    Real* p = f4 + 4 * dn[d].node;
    const __m256d t = _mm256_maskload_pd(target + 3 * d, xyz);
    const __m256d pull = _mm256_sub_pd(t, _mm256_load_pd(x4 + 4 * dn[d].node));  // lane 3: 0 - 0
    _mm256_store_pd(p, _mm256_fmadd_pd(_mm256_set1_pd(dn[d].stiffness), pull, _mm256_load_pd(p)));
  }
}

// loads four AoS4 nodes, zeroes them (f4 is all zero between calls) and converts them
PHYSFACE_KERNEL_INLINE void take4(Real* __restrict f4, __m256d* o) {
  const __m256d v0 = _mm256_load_pd(f4), v1 = _mm256_load_pd(f4 + 4), v2 = _mm256_load_pd(f4 + 8);
  const __m256d v3 = _mm256_load_pd(f4 + 12), zero = _mm256_setzero_pd();
  for (int k = 0; k < 4; ++k) _mm256_store_pd(f4 + 4 * k, zero);
  aos4_to_xyz(v0, v1, v2, v3, o);
}

void copy_out(Real* __restrict f4, Real* __restrict f, Index n, bool add) {
  Index v = 0;
  for (; v + 4 <= n; v += 4) {
    __m256d o[3];
    take4(f4 + 4 * v, o);
    for (int k = 0; k < 3; ++k) {
      Real* p = f + 3 * v + 4 * k;
      _mm256_storeu_pd(p, add ? _mm256_add_pd(_mm256_loadu_pd(p), o[k]) : o[k]);
    }
  }
  const Index tail = v;
  for (; v < n; ++v)
    for (int c = 0; c < 3; ++c) f[3 * v + c] = add ? f[3 * v + c] + f4[4 * v + c] : f4[4 * v + c];
  std::fill(f4 + 4 * tail, f4 + 4 * n, 0.0);  // the tail nodes (the caller clears the sinks)
}

// per-node inverse mass or damping spread over the twelve coordinates of four nodes:
// n0 n0 n0 n1 | n1 n1 n2 n2 | n2 n3 n3 n3
PHYSFACE_KERNEL_INLINE void spread4(const Real* p, __m256d* o) {
  const __m256d w = _mm256_loadu_pd(p);
  o[0] = _mm256_permute4x64_pd(w, 0x40), o[1] = _mm256_permute4x64_pd(w, 0xA5), o[2] = _mm256_permute4x64_pd(w, 0xFE);
}

// a = w (f - gamma v) for twelve coordinates (the scalar passes' arithmetic, operation by operation)
PHYSFACE_KERNEL_INLINE __m256d accel4(__m256d w, __m256d g, __m256d f, __m256d vel) {
  return _mm256_mul_pd(w, _mm256_sub_pd(f, _mm256_mul_pd(g, vel)));
}

void accel_out(const Real* __restrict inv_m, const Real* __restrict gamma, Real* __restrict f4,
               const Real* __restrict vel, Real* __restrict f, Real* __restrict a, Index n) {
  Index v = 0;
  for (; v + 4 <= n; v += 4) {
    __m256d o[3], ws[3], gs[3];
    take4(f4 + 4 * v, o);
    spread4(inv_m + v, ws);
    spread4(gamma + v, gs);
    for (int k = 0; k < 3; ++k) {
      const Index i = 3 * v + 4 * k;
      _mm256_storeu_pd(f + i, o[k]);
      _mm256_storeu_pd(a + i, accel4(ws[k], gs[k], o[k], _mm256_loadu_pd(vel + i)));
    }
  }
  const Index tail = v;
  for (; v < n; ++v)
    for (int c = 0; c < 3; ++c) {
      const Index i = 3 * v + c;
      f[i] = f4[4 * v + c];
      a[i] = inv_m[v] * (f[i] - gamma[v] * vel[i]);
    }
  std::fill(f4 + 4 * tail, f4 + 4 * n, 0.0);  // the tail nodes (the caller clears the sinks)
}

// twelve xyz-interleaved doubles -> four AoS4 nodes (the inverse of aos4_to_xyz)
PHYSFACE_KERNEL_INLINE void xyz_to_aos4(const __m256d* i, Real* __restrict x4) {
  const __m256d zero = _mm256_setzero_pd();
  _mm256_store_pd(x4, _mm256_blend_pd(i[0], zero, 8));                                                  // x0 y0 z0
  _mm256_store_pd(x4 + 4, _mm256_blend_pd(_mm256_permute4x64_pd(_mm256_permute2f128_pd(i[0], i[1], 0x21), 0xF9),
                                          zero, 8));                                                    // x1 y1 z1
  _mm256_store_pd(x4 + 8, _mm256_blend_pd(_mm256_permute2f128_pd(i[1], i[2], 0x21), zero, 8));          // x2 y2 z2
  _mm256_store_pd(x4 + 12, _mm256_blend_pd(_mm256_permute4x64_pd(i[2], 0xF9), zero, 8));                // x3 y3 z3
}


// four AoS4 nodes of f4 (+ f4b) as twelve xyz-interleaved doubles; both left zero
PHYSFACE_KERNEL_INLINE void take4(Real* __restrict f4, Real* __restrict f4b, __m256d* o) {
  if (!f4b) return take4(f4, o);
  __m256d v[4];
  const __m256d zero = _mm256_setzero_pd();
  for (int k = 0; k < 4; ++k) {
    v[k] = _mm256_add_pd(_mm256_load_pd(f4 + 4 * k), _mm256_load_pd(f4b + 4 * k));
    _mm256_store_pd(f4 + 4 * k, zero);
    _mm256_store_pd(f4b + 4 * k, zero);
  }
  aos4_to_xyz(v[0], v[1], v[2], v[3], o);
}

// the same arithmetic as k_scalar::rk2_first / rk2_second, four nodes at a time
void rk2_first(const Real* __restrict inv_m, const Real* __restrict gamma, Real* __restrict f4, Real* __restrict f4b,
               const Real* __restrict x, const Real* __restrict v, Real* __restrict x4, Real* __restrict v1, Real hh,
               Index n) {
  const __m256d hv = _mm256_set1_pd(hh);
  Index k = 0;
  for (; k + 4 <= n; k += 4) {
    __m256d o[3], ws[3], gs[3], x1[3];
    take4(f4 + 4 * k, f4b ? f4b + 4 * k : nullptr, o);
    spread4(inv_m + k, ws);
    spread4(gamma + k, gs);
    for (int c = 0; c < 3; ++c) {
      const Index i = 3 * k + 4 * c;
      const __m256d vel = _mm256_loadu_pd(v + i), a = accel4(ws[c], gs[c], o[c], vel);
      x1[c] = _mm256_add_pd(_mm256_loadu_pd(x + i), _mm256_mul_pd(hv, vel));
      _mm256_storeu_pd(v1 + i, _mm256_add_pd(vel, _mm256_mul_pd(hv, a)));
    }
    xyz_to_aos4(x1, x4 + 4 * k);
  }
  k_scalar::rk2_first(inv_m + k, gamma + k, f4 + 4 * k, f4b ? f4b + 4 * k : nullptr, x + 3 * k, v + 3 * k, x4 + 4 * k,
                      v1 + 3 * k, hh, n - k);
}
void rk2_second(const Real* __restrict inv_m, const Real* __restrict gamma, Real* __restrict f4, Real* __restrict f4b,
                const Real* __restrict v1, Real* __restrict x, Real* __restrict v, Real h, Index n) {
  const __m256d hv = _mm256_set1_pd(h);
  Index k = 0;
  for (; k + 4 <= n; k += 4) {
    __m256d o[3], ws[3], gs[3];
    take4(f4 + 4 * k, f4b ? f4b + 4 * k : nullptr, o);
    spread4(inv_m + k, ws);
    spread4(gamma + k, gs);
    for (int c = 0; c < 3; ++c) {
      const Index i = 3 * k + 4 * c;
      const __m256d vel = _mm256_loadu_pd(v1 + i), a = accel4(ws[c], gs[c], o[c], vel);
      _mm256_storeu_pd(x + i, _mm256_add_pd(_mm256_loadu_pd(x + i), _mm256_mul_pd(hv, vel)));
      _mm256_storeu_pd(v + i, _mm256_add_pd(_mm256_loadu_pd(v + i), _mm256_mul_pd(hv, a)));
    }
  }
  k_scalar::rk2_second(inv_m + k, gamma + k, f4 + 4 * k, f4b ? f4b + 4 * k : nullptr, v1 + 3 * k, x + 3 * k,
                       v + 3 * k, h, n - k);
}

}  // namespace k_avx2
#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif

// ---------------------------------------------------------------- AVX-512, 8 doubles per pack
// clang (the fuzz build) has no GCC target pragma; its attribute form does the same
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx512f,avx512vl,avx2,fma"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx512f,avx512vl,avx2,fma")
#endif
namespace k_avx512 {

constexpr int W = 8;
struct P {
  __m512d v;
  P() = default;
  P(__m512d a) : v(a) {}
  P(double a) : v(_mm512_set1_pd(a)) {}
};
inline P operator+(P a, P b) { return _mm512_add_pd(a.v, b.v); }
inline P operator-(P a, P b) { return _mm512_sub_pd(a.v, b.v); }
inline P operator*(P a, P b) { return _mm512_mul_pd(a.v, b.v); }
inline P load(const Real* p) { return _mm512_load_pd(p); }
inline P fmadd(P a, P b, P c) { return _mm512_fmadd_pd(a.v, b.v, c.v); }
inline P fmsub(P a, P b, P c) { return _mm512_fmsub_pd(a.v, b.v, c.v); }
inline P fnmadd(P a, P b, P c) { return _mm512_fnmadd_pd(a.v, b.v, c.v); }
inline P operator/(P a, P b) { return _mm512_div_pd(a.v, b.v); }
inline P sqrt(P a) { return _mm512_sqrt_pd(a.v); }
// 14-bit estimate and two Newton steps y (3/2 - x y^2 / 2): relative error ~1e-16, and about a
// third of the cost of the square root and division it replaces (both unpipelined on this core)
inline P rsqrt(P a) {
  const __m512d half_a = _mm512_mul_pd(_mm512_set1_pd(0.5), a.v), three_halves = _mm512_set1_pd(1.5);
  __m512d y = _mm512_rsqrt14_pd(a.v);
  y = _mm512_mul_pd(y, _mm512_fnmadd_pd(_mm512_mul_pd(half_a, y), y, three_halves));
  y = _mm512_mul_pd(y, _mm512_fnmadd_pd(_mm512_mul_pd(half_a, y), y, three_halves));
  return y;
}
inline P max(P a, P b) { return _mm512_max_pd(a.v, b.v); }
inline P select_pos(P c, P a, P b) {
  return _mm512_mask_blend_pd(_mm512_cmp_pd_mask(c.v, _mm512_setzero_pd(), _CMP_GT_OQ), b.v, a.v);
}
struct V3 {
  P x, y, z;
};
// two AoS4 nodes per zmm: elements (0,1), (2,3), (4,5), (6,7)
PHYSFACE_KERNEL_INLINE __m512d load2(const Real* x4, std::uint32_t a, std::uint32_t b) {
  return _mm512_insertf64x4(_mm512_zextpd256_pd512(_mm256_load_pd(x4 + a)), _mm256_load_pd(x4 + b), 1);
}
struct Nodes {
  __m512d p[4];
};
PHYSFACE_KERNEL_INLINE Nodes load_nodes(const Real* x4, const std::uint32_t* o) {
  return {{load2(x4, o[0], o[1]), load2(x4, o[2], o[3]), load2(x4, o[4], o[5]), load2(x4, o[6], o[7])}};
}
// four pair vectors -> x, y, z packs in element order 0..7
PHYSFACE_KERNEL_INLINE V3 to_soa(__m512d d01, __m512d d23, __m512d d45, __m512d d67) {
  const __m512i sel_x = _mm512_set_epi64(13, 9, 12, 8, 5, 1, 4, 0);
  const __m512i sel_z = _mm512_set_epi64(15, 11, 14, 10, 7, 3, 6, 2);
  const __m512d t0 = _mm512_unpacklo_pd(d01, d23), t1 = _mm512_unpackhi_pd(d01, d23);  // x0 x2 z0 z2 x1 x3 z1 z3 | y..
  const __m512d t2 = _mm512_unpacklo_pd(d45, d67), t3 = _mm512_unpackhi_pd(d45, d67);
  return {_mm512_permutex2var_pd(t0, sel_x, t2), _mm512_permutex2var_pd(t1, sel_x, t3),
          _mm512_permutex2var_pd(t0, sel_z, t2)};
}
PHYSFACE_KERNEL_INLINE V3 rel(const Real* x4, const std::uint32_t* o, const Nodes& b) {
  return to_soa(_mm512_sub_pd(load2(x4, o[0], o[1]), b.p[0]), _mm512_sub_pd(load2(x4, o[2], o[3]), b.p[1]),
                _mm512_sub_pd(load2(x4, o[4], o[5]), b.p[2]), _mm512_sub_pd(load2(x4, o[6], o[7]), b.p[3]));
}
// alpha, beta and knee of eight slots from their class ids (see ForceLayout::class_alpha): a
// permutation of the table's first eight entries when that is all of it (the usual case), else gathers
PHYSFACE_KERNEL_INLINE void class_params(const ForceLayout& L, const std::uint32_t* cls, P rest, P& alpha, P& beta,
                                         P& knee) {
  const __m256i c = _mm256_load_si256(reinterpret_cast<const __m256i*>(cls));
  if (L.n_classes <= 8) {
    const __m512i i = _mm512_cvtepu32_epi64(c);
    alpha = _mm512_permutexvar_pd(i, _mm512_load_pd(L.class_alpha.data()));
    beta = _mm512_permutexvar_pd(i, _mm512_load_pd(L.class_beta.data()));
    knee = _mm512_mul_pd(_mm512_permutexvar_pd(i, _mm512_load_pd(L.class_knee_ratio.data())), rest.v);
  } else {
    alpha = _mm512_i32gather_pd(c, L.class_alpha.data(), 8);
    beta = _mm512_i32gather_pd(c, L.class_beta.data(), 8);
    knee = _mm512_mul_pd(_mm512_i32gather_pd(c, L.class_knee_ratio.data(), 8), rest.v);
  }
}
PHYSFACE_KERNEL_INLINE void add4(Real* p, __m256d v) { _mm256_store_pd(p, _mm256_add_pd(_mm256_load_pd(p), v)); }
// adds the two nodes of a pair vector
PHYSFACE_KERNEL_INLINE void add_pair(Real* f4, __m512d g, std::uint32_t a, std::uint32_t b) {
  add4(f4 + a, _mm512_castpd512_pd256(g));
  add4(f4 + b, _mm512_extractf64x4_pd(g, 1));
}
PHYSFACE_KERNEL_INLINE void scatter_add(Real* f4, const V3& g, const std::uint32_t* o) {
  const __m512d z = _mm512_setzero_pd();
  const __m512i lo = _mm512_set_epi64(11, 10, 3, 2, 9, 8, 1, 0), hi = _mm512_set_epi64(15, 14, 7, 6, 13, 12, 5, 4);
  const __m512d a = _mm512_unpacklo_pd(g.x.v, g.y.v), b = _mm512_unpackhi_pd(g.x.v, g.y.v);  // x0 y0 x2 y2.. | x1 y1..
  const __m512d c = _mm512_unpacklo_pd(g.z.v, z), d = _mm512_unpackhi_pd(g.z.v, z);          // z0 0 z2 0.. | z1 0..
  add_pair(f4, _mm512_permutex2var_pd(a, lo, c), o[0], o[2]);  // x0 y0 z0 0 | x2 y2 z2 0
  add_pair(f4, _mm512_permutex2var_pd(b, lo, d), o[1], o[3]);
  add_pair(f4, _mm512_permutex2var_pd(a, hi, c), o[4], o[6]);
  add_pair(f4, _mm512_permutex2var_pd(b, hi, d), o[5], o[7]);
}
inline P loadu(const Real* p) { return _mm512_loadu_pd(p); }
inline P only_on(const std::uint8_t* on, Index s, P f) { return _mm512_maskz_mov_pd(on[s / 8], f.v); }
inline void storeu(Real* p, P a) { _mm512_storeu_pd(p, a.v); }
PHYSFACE_KERNEL_INLINE V3 soa_nodes(const Real* x4, Index v) {
  const Real* p = x4 + 4 * v;
  return to_soa(_mm512_loadu_pd(p), _mm512_loadu_pd(p + 8), _mm512_loadu_pd(p + 16), _mm512_loadu_pd(p + 24));
}

#include "sim/forces_kernels_internal.h"

struct SpringPack {
  __m512d d[4];  // pairs of AoS differences: springs (0,1), (2,3), (4,5), (6,7)
  __m512d s;
};

template <bool Paper>
PHYSFACE_KERNEL_INLINE SpringPack spring_pack(const ForceLayout& L, const Real* __restrict x4, Index q) {
  const std::uint32_t* __restrict oi = L.spring_oi.data() + q;
  const std::uint32_t* __restrict oj = L.spring_oj.data() + q;
  SpringPack p;
  for (int k = 0; k < 4; ++k)
    p.d[k] = _mm512_sub_pd(load2(x4, oj[2 * k], oj[2 * k + 1]), load2(x4, oi[2 * k], oi[2 * k + 1]));
  const V3 d = to_soa(p.d[0], p.d[1], p.d[2], p.d[3]);
  P alpha, beta, knee;
  const P rest = load(L.spring_rest.data() + q);
  class_params(L, L.spring_class.data() + q, rest, alpha, beta, knee);
  p.s = spring_factor<Paper>(d, rest, alpha, beta, knee).v;
  return p;
}

// software-pipelined like the AVX2 version
template <bool Paper>
void springs(const ForceLayout& L, const Real* __restrict x4, Real* __restrict f4) {
  const std::uint32_t* __restrict oi = L.spring_oi.data();
  const std::uint32_t* __restrict oj = L.spring_oj.data();
  const __m512i pair[4] = {_mm512_set_epi64(1, 1, 1, 1, 0, 0, 0, 0), _mm512_set_epi64(3, 3, 3, 3, 2, 2, 2, 2),
                           _mm512_set_epi64(5, 5, 5, 5, 4, 4, 4, 4), _mm512_set_epi64(7, 7, 7, 7, 6, 6, 6, 6)};
  const __m512d zero = _mm512_setzero_pd();
  SpringPack cur = spring_pack<Paper>(L, x4, 0);
  for (Index q = 0; q < L.spring_slots; q += 8) {
    const SpringPack next = spring_pack<Paper>(L, x4, q + 8);
    for (int k = 0; k < 4; ++k) {
      const __m512d F = _mm512_mul_pd(cur.d[k], _mm512_permutexvar_pd(pair[k], cur.s));
      add_pair(f4, F, oi[q + 2 * k], oi[q + 2 * k + 1]);
      add_pair(f4, _mm512_sub_pd(zero, F), oj[q + 2 * k], oj[q + 2 * k + 1]);
    }
    cur = next;
  }
}

// fans: two groups (A: slots 0-3, B: slots 4-7) of four springs around a shared node per pack
template <bool Paper>
PHYSFACE_KERNEL_INLINE SpringPack fan_pack(const ForceLayout& L, const Real* __restrict x4, Index q) {
  const std::uint32_t* __restrict oj = L.fan_oj.data() + q;
  const __m512d xa = _mm512_broadcast_f64x4(_mm256_load_pd(x4 + L.fan_oi[q / 4]));
  const __m512d xb = _mm512_broadcast_f64x4(_mm256_load_pd(x4 + L.fan_oi[q / 4 + 1]));
  SpringPack p;
  p.d[0] = _mm512_sub_pd(load2(x4, oj[0], oj[1]), xa);
  p.d[1] = _mm512_sub_pd(load2(x4, oj[2], oj[3]), xa);
  p.d[2] = _mm512_sub_pd(load2(x4, oj[4], oj[5]), xb);
  p.d[3] = _mm512_sub_pd(load2(x4, oj[6], oj[7]), xb);
  const V3 d = to_soa(p.d[0], p.d[1], p.d[2], p.d[3]);
  P alpha, beta, knee;
  const P rest = load(L.fan_rest.data() + q);
  class_params(L, L.fan_class.data() + q, rest, alpha, beta, knee);
  p.s = spring_factor<Paper>(d, rest, alpha, beta, knee).v;
  return p;
}

template <bool Paper>
void fans(const ForceLayout& L, const Real* __restrict x4, Real* __restrict f4) {
  const std::uint32_t* __restrict oj = L.fan_oj.data();
  const __m512i pair[4] = {_mm512_set_epi64(1, 1, 1, 1, 0, 0, 0, 0), _mm512_set_epi64(3, 3, 3, 3, 2, 2, 2, 2),
                           _mm512_set_epi64(5, 5, 5, 5, 4, 4, 4, 4), _mm512_set_epi64(7, 7, 7, 7, 6, 6, 6, 6)};
  const __m512d zero = _mm512_setzero_pd();
  SpringPack cur = fan_pack<Paper>(L, x4, 0);
  for (Index q = 0; q < L.fan_slots; q += 8) {
    const SpringPack next = fan_pack<Paper>(L, x4, q + 8);
    __m512d F[4];
    for (int k = 0; k < 4; ++k) {
      F[k] = _mm512_mul_pd(cur.d[k], _mm512_permutexvar_pd(pair[k], cur.s));
      add_pair(f4, _mm512_sub_pd(zero, F[k]), oj[q + 2 * k], oj[q + 2 * k + 1]);
    }
    const __m512d fa = _mm512_add_pd(F[0], F[1]), fb = _mm512_add_pd(F[2], F[3]);
    add4(f4 + L.fan_oi[q / 4], _mm256_add_pd(_mm512_castpd512_pd256(fa), _mm512_extractf64x4_pd(fa, 1)));
    add4(f4 + L.fan_oi[q / 4 + 1], _mm256_add_pd(_mm512_castpd512_pd256(fb), _mm512_extractf64x4_pd(fb, 1)));
    cur = next;
  }
}

}  // namespace k_avx512
#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif

// ---------------------------------------------------------------- dispatch
struct Kernels {
  void (*springs_continuous)(const ForceLayout&, const Real*, Real*);
  void (*springs_paper)(const ForceLayout&, const Real*, Real*);
  void (*fans_continuous)(const ForceLayout&, const Real*, Real*);
  void (*fans_paper)(const ForceLayout&, const Real*, Real*);
  void (*runs_continuous)(const ForceLayout&, const Real*, Real*, Real*);
  void (*runs_paper)(const ForceLayout&, const Real*, Real*, Real*);
  // [prefetch][paper][parts: 1 springs, 2 volume, 3 both]
  void (*cells[2][2][4])(const ForceLayout&, const Real*, Real*);
  void (*tets)(const ForceLayout&, const Real*, Real*);
  void (*prisms)(const ForceLayout&, const Real*, Real*);
  void (*copy_in)(const Real*, Real*, Index);
  // the drives listed in only[0, n_only) (all with a null list)
  void (*drives)(const std::vector<DriveNode>&, const Real*, const Real*, Real*, const std::uint32_t* only,
                 Index n_only);
  void (*copy_out)(Real*, Real*, Index, bool);
  void (*accel_out)(const Real*, const Real*, Real*, const Real*, Real*, Real*, Index);
  void (*rk2_first)(const Real*, const Real*, Real*, Real*, const Real*, const Real*, Real*, Real*, Real, Index);
  void (*rk2_second)(const Real*, const Real*, Real*, Real*, const Real*, Real*, Real*, Real, Index);
};

// the same kernel set from each instruction-set namespace; the AVX-512 set reuses the AVX2 copy,
// drive and output passes (they are memory-bound, wider vectors gain nothing there)
#define PHYSFACE_KERNEL_SET(ns, io)                                                                \
  {ns::springs<false>, ns::springs<true>, ns::fans<false>, ns::fans<true>, ns::run_kernel<false>,  \
   ns::run_kernel<true>,                                                                           \
   {{{nullptr, ns::cell_kernel<false, 1, false>, ns::cell_kernel<false, 2, false>,                  \
      ns::cell_kernel<false, 3, false>},                                                           \
     {nullptr, ns::cell_kernel<true, 1, false>, ns::cell_kernel<true, 2, false>,                   \
      ns::cell_kernel<true, 3, false>}},                                                           \
    {{nullptr, ns::cell_kernel<false, 1, true>, ns::cell_kernel<false, 2, true>,                    \
      ns::cell_kernel<false, 3, true>},                                                            \
     {nullptr, ns::cell_kernel<true, 1, true>, ns::cell_kernel<true, 2, true>,                     \
      ns::cell_kernel<true, 3, true>}}},                                                           \
   ns::tet_kernel, ns::prism_kernel, io::copy_in, io::drives, io::copy_out, io::accel_out, io::rk2_first,      \
   io::rk2_second}
constexpr Kernels kKernels[3] = {PHYSFACE_KERNEL_SET(k_scalar, k_scalar), PHYSFACE_KERNEL_SET(k_avx2, k_avx2),
                                 PHYSFACE_KERNEL_SET(k_avx512, k_avx2)};
#undef PHYSFACE_KERNEL_SET

detail::ForceIsa detect_isa() {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl")) return detail::ForceIsa::avx512;
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return detail::ForceIsa::avx2;
  return detail::ForceIsa::scalar;
}

std::atomic<int>& isa_slot() {
  static std::atomic<int> slot{static_cast<int>(detect_isa())};
  return slot;
}

const Kernels& kernels() { return kKernels[isa_slot().load(std::memory_order_relaxed)]; }

// the buffers normally come from make_force_buffers(model); anything smaller is grown once
void fit(ForceBuffers& b, const FaceModel& m) {
  const auto size = static_cast<std::size_t>(4 * (m.n_nodes + m.force_layout.n_sinks()));
  if (b.x4.size() < size) b.x4.assign(size, 0.0);
  if (b.f4.size() < size) b.f4.assign(size, 0.0);
  if (!m.force_layout.parts.empty() && b.f4_second.size() < size) b.f4_second.assign(size, 0.0);
  size_run_buffers(b, m);
  size_half_drives(b, m);
}

// the sink nodes after the n real ones (copy_out and accel_out clear only the real ones)
void clear_sinks(const FaceModel& m, Real* f4) {
  std::fill(f4 + 4 * m.n_nodes, f4 + 4 * (m.n_nodes + m.force_layout.n_sinks()), 0.0);
}

// one layout's terms into f4; parts: 1 springs, 2 volume terms, 3 both. Cells first, then the
// springs outside cells (offset runs, fans, then the plain list), then the elements outside cells.
void run_layout(const Kernels& k, const ForceLayout& L, SpringLaw law, int parts, const Real* x4, Real* f4,
                Real* run_soa) {
  const bool paper = law == SpringLaw::paper;
  if (L.cell_slots > 0) k.cells[L.prefetch_cells][paper][parts](L, x4, f4);
  if (parts & 1) {
    if (!L.runs.empty()) (paper ? k.runs_paper : k.runs_continuous)(L, x4, f4, run_soa);
    if (L.fan_slots > 0) (paper ? k.fans_paper : k.fans_continuous)(L, x4, f4);
    if (L.spring_slots > 0) (paper ? k.springs_paper : k.springs_continuous)(L, x4, f4);
  }
  if (parts & 2) {
    if (L.tet_slots > 0) k.tets(L, x4, f4);
    if (L.prism_slots > 0) k.prisms(L, x4, f4);
  }
}

// every layout of the model in order (the whole one, or the two halves and the cut)
void run_all(const Kernels& k, const FaceModel& m, int parts, ForceBuffers& b) {
  const ForceLayout& top = m.force_layout;
  if (top.parts.empty()) return run_layout(k, top, m.spring_law, parts, b.x4.data(), b.f4.data(), b.run_soa[0].data());
  for (std::size_t p = 0; p < top.parts.size(); ++p)
    run_layout(k, top.parts[p], m.spring_law, parts, b.x4.data(), b.f4.data(), b.run_soa[p].data());
}

// the lids' contact with the eyeballs (FaceModel::contact_nodes) at positions of stride S (3: plain,
// 4: AoS4) into forces of the same stride; with half >= 0 only that half's nodes of a partitioned
// layout. A node inside its ball's contact radius R, at distance d from the centre, is pushed out
// by k (R - d) along the radius.
template <int S>
void contact_forces(const FaceModel& m, const Real* __restrict x, Real* __restrict f, int half) {
  const Real k = m.contact_stiffness;
  for (std::size_t c = 0; c < m.contact_nodes.size(); ++c) {
    const Index n = m.contact_nodes[c];
    if (half >= 0 && m.force_layout.node_half[n] != half) continue;
    const Eyeball& ball = m.contact_ball[m.contact_node_ball[c]];
    const Real dx = x[S * n] - ball.centre.x(), dy = x[S * n + 1] - ball.centre.y(), dz = x[S * n + 2] - ball.centre.z();
    const Real d2 = dx * dx + dy * dy + dz * dz;
    if (!(d2 < ball.radius * ball.radius) || d2 == 0) continue;  // outside (or at the centre: no direction)
    const Real d = std::sqrt(d2);
    const Real push = k * (ball.radius - d) / d;
    f[S * n] += push * dx, f[S * n + 1] += push * dy, f[S * n + 2] += push * dz;
  }
}

// the lid margins' contact with each other (FaceModel::lid_pairs), strides as above; part -1: every
// pair, 0 or 1: the pairs with both nodes in that half of a partitioned layout, 2: those across its cut
template <int S>
void lid_forces(const FaceModel& m, const Real* __restrict x, Real* __restrict f, int part) {
  const Real k = m.contact_stiffness;
  for (std::size_t p = 0; p < m.lid_pairs.size(); ++p) {
    const Index u = m.lid_pairs[p][0], l = m.lid_pairs[p][1];
    if (part >= 0) {
      const int hu = m.force_layout.node_half[u], hl = m.force_layout.node_half[l];
      if ((hu == hl ? hu : 2) != part) continue;
    }
    const Vec3& e = m.lid_pair_dir[p];
    const Real g = (x[S * u] - x[S * l]) * e.x() + (x[S * u + 1] - x[S * l + 1]) * e.y() + (x[S * u + 2] - x[S * l + 2]) * e.z();
    if (!(g < m.lid_gap)) continue;
    const Real push = k * (m.lid_gap - g);
    for (int c = 0; c < 3; ++c) f[S * u + c] += push * e[c], f[S * l + c] -= push * e[c];
  }
}

// positions into x4 and gravity into f4 for nodes [lo, hi) (f4 is zero between calls)
void start_nodes(const FaceModel& m, const Real* __restrict x, Real* __restrict x4, Real* __restrict f4, Index lo,
                 Index hi) {
  if (x)
    for (Index v = lo; v < hi; ++v)
      x4[4 * v] = x[3 * v], x4[4 * v + 1] = x[3 * v + 1], x4[4 * v + 2] = x[3 * v + 2], x4[4 * v + 3] = 0;
  if (m.has_gravity)
    for (Index v = lo; v < hi; ++v) {
      const Real mass = m.node_mass[v];
      f4[4 * v] = mass * m.gravity.x(), f4[4 * v + 1] = mass * m.gravity.y(), f4[4 * v + 2] = mass * m.gravity.z();
    }
}

// all static forces of eq. 4 at the positions in x4 into f4 (gravity first, then springs,
// volumes, drives); one layout
void layout_forces_f4(const FaceModel& m, const Kernels& k, const Real* drive_target, ForceBuffers& b) {
  const Index n = m.n_nodes;
  Real* __restrict f4 = b.f4.data();
  const Real* __restrict x4 = b.x4.data();
  if (m.has_gravity) {
    for (Index v = 0; v < n; ++v) {
      const Real mass = m.node_mass[v];
      f4[4 * v] = mass * m.gravity.x(), f4[4 * v + 1] = mass * m.gravity.y(), f4[4 * v + 2] = mass * m.gravity.z();
      f4[4 * v + 3] = 0;
    }
  }  // else f4 is already zero
  run_layout(k, m.force_layout, m.spring_law, 3, x4, f4, b.run_soa[0].data());
  if (m.has_drives()) k.drives(m.drives, drive_target, x4, f4, nullptr, 0);
  if (m.has_eye_contact()) contact_forces<4>(m, x4, f4, -1), lid_forces<4>(m, x4, f4, -1);
}

// the same at positions x (copied into x4 first)
void static_forces_f4(const FaceModel& m, const Kernels& k, const Real* x, const Real* drive_target,
                      ForceBuffers& b) {
  k.copy_in(x, b.x4.data(), m.n_nodes);
  layout_forces_f4(m, k, drive_target, b);
}

// The partitioned model (ForceLayout::parts): `n_passes` force evaluations in one parallel region.
// Pass p copies xs[p] into x4 first (a null xs[p]: x4 already holds the positions, written by the
// previous pass's output), then out(p, f4, f4b, lo, hi) consumes the force f4 (+ f4b if not null)
// of nodes [lo, hi) and must leave them zero there (an update that may write the next pass's
// positions into x4). Node loops run in ranges of whole 4-node blocks (the SIMD output passes then
// treat every node alike). Each half has its own accumulator (f4, f4_second: sharing f4's cache
// lines between the threads measured as slow as one thread) for its nodes' gravity, terms and
// drives; the terms across the cut go into f4 after the first half's. The blocks the cut touches
// (or that hold nodes of both halves: ForceLayout::half_late) are output from f4 + f4_second, the
// others from their half's accumulator alone. The same sums in the same order whatever the thread
// count, so the result does not depend on it.
template <class Out>
void partitioned_passes(const FaceModel& m, const Kernels& k, int n_passes, const Real* const* xs,
                        const Real* drive_target, ForceBuffers& b, const Out& out) {
  const ForceLayout& top = m.force_layout;
  Real* f4 = b.f4.data();
  Real* f4b = b.f4_second.data();
  Real* const fh[2] = {f4, f4b};  // each half's accumulator
  Real* x4 = b.x4.data();
  // each half's drives (drives are attached after the layout is built, so they are split here,
  // once per call)
  if (m.has_drives()) {
    for (auto& list : b.half_drives) list.clear();
    for (std::size_t d = 0; d < m.drives.size(); ++d)
      b.half_drives[top.node_half[m.drives[d].node]].push_back(static_cast<std::uint32_t>(d));
  }
  auto half = [&](int h) {
    run_layout(k, top.parts[h], m.spring_law, 3, x4, fh[h], b.run_soa[h].data());
    if (m.has_drives())
      k.drives(m.drives, drive_target, x4, fh[h], b.half_drives[h].data(), static_cast<Index>(b.half_drives[h].size()));
    if (m.has_eye_contact()) contact_forces<4>(m, x4, fh[h], h), lid_forces<4>(m, x4, fh[h], h);
  };
  // the input pass of one half's nodes (run by the thread that then runs that half: its positions
  // stay in that core's cache)
  auto start_half = [&](int p, int h) {
    const std::vector<Index>& runs = top.half_nodes[h];
    if (xs[p] || m.has_gravity)
      for (std::size_t r = 0; r < runs.size(); r += 2) start_nodes(m, xs[p], x4, fh[h], runs[r], runs[r + 1]);
  };
  // the output of the blocks in `runs`: from their half's accumulator alone (early blocks), or
  // from f4 + f4b (late ones: the cut's terms are in f4)
  auto finish_runs = [&](int p, const std::vector<Index>& runs, Real* own) {
    for (std::size_t r = 0; r < runs.size(); r += 2) {
      const Index lo = runs[r], hi = runs[r + 1];
      if (hi > lo) out(p, (own ? own : f4) + 4 * lo, own ? nullptr : f4b + 4 * lo, lo, hi);
    }
  };
  auto cut = [&] {
    run_layout(k, top.parts[2], m.spring_law, 3, x4, f4, b.run_soa[2].data());
    if (m.has_eye_contact()) lid_forces<4>(m, x4, f4, 2);
  };
#ifdef _OPENMP
  if (b.threads > 1) {
    // Two threads, but neither ever waits for work the other has not started: each phase holds two
    // tasks that either thread claims: the halves (each with its input pass and its drives), then
    // the output pass (each half's blocks). Thread 0 comes with task 0 claimed at publication, so
    // each half's data stays in one core's cache from phase to phase (left to a race for the
    // claim, the halves changed cores in about one phase in six), and after task 0 it adds the
    // terms across the cut into f4 while the other half may still be running (that half writes
    // only f4_second). On a machine whose other core is busy the helper is often descheduled, and
    // OpenMP barriers (which wait for every thread, spinning by default) then measured 20-60x
    // slower than one thread; with claiming, thread 0 simply does the unclaimed task itself. The
    // helper sleeps (futex) between phases. Who runs a task does not change what it computes.
    constexpr std::uint64_t kExit = ~std::uint64_t(0);
    std::atomic<std::uint64_t> word{0};  // (phase << 8) | next task index to claim
    std::atomic<int> done{0};            // tasks finished in the current phase
    std::atomic<int> inputs{0};          // input passes done in the current phase (the cut reads both)
    // phase ph = 1, 2, ...: kind (ph - 1) % 2 (0 the halves, 1 the output pass) of pass (ph - 1) / 2
    auto run_task = [&](int kind, int pass, int task) {
      if (kind == 0) {
        start_half(pass, task);
        inputs.fetch_add(1, std::memory_order_release);
        half(task);
      } else {
        finish_runs(pass, top.half_early[task], fh[task]);
        finish_runs(pass, top.half_late[task], nullptr);
      }
    };
    // runs task 0 (thread 0), then claims and runs tasks of phase `ph` until none is left
    auto work = [&](std::uint64_t ph, bool with_task_0) {
      const int kind = static_cast<int>((ph - 1) % 2), pass = static_cast<int>((ph - 1) / 2);
      if (with_task_0) {
        run_task(kind, pass, 0);
        done.fetch_add(1, std::memory_order_release);
      }
      std::uint64_t w = word.load(std::memory_order_acquire);
      while ((w >> 8) == ph && (w & 0xff) < 2) {
        if (word.compare_exchange_weak(w, w + 1, std::memory_order_acq_rel)) {
          run_task(kind, pass, static_cast<int>(w & 0xff));
          done.fetch_add(1, std::memory_order_release);
          w = word.load(std::memory_order_acquire);
        }
      }
      if (with_task_0 && kind == 0) {
        // task 1 is claimed by now (run above if the helper had not): its input pass is under way
        while (inputs.load(std::memory_order_acquire) < 2) _mm_pause();
        cut();
      }
    };
#pragma omp parallel num_threads(2)
    {
      if (omp_get_thread_num() == 0) {
        std::uint64_t ph = 0;
        auto publish = [&] {
          done.store(0, std::memory_order_relaxed);
          inputs.store(0, std::memory_order_relaxed);
          word.store(++ph << 8 | 1, std::memory_order_release);
          word.notify_one();
          work(ph, true);
          for (int spins = 0; done.load(std::memory_order_acquire) < 2; ++spins)
            if (spins > 64) std::this_thread::yield();
        };
        for (int p = 0; p < n_passes; ++p) {
          publish();  // the halves (each with its input pass and drives), and the cut
          publish();  // the output pass
        }
        word.store(kExit, std::memory_order_release);
        word.notify_one();
      } else if (omp_get_thread_num() == 1) {
        std::uint64_t seen = 0;
        for (;;) {
          std::uint64_t w = word.load(std::memory_order_acquire);
          // spin (~5 ms) before sleeping: the next phase comes within microseconds, and waking a
          // sleeping helper on this VM measured slower than doing the phase on one thread
          for (int spins = 0; (w >> 8) == seen && w != kExit; ++spins) {
            if (spins < (1 << 18)) _mm_pause();
            else word.wait(w, std::memory_order_acquire);
            w = word.load(std::memory_order_acquire);
          }
          if (w == kExit) break;
          seen = w >> 8;
          work(seen, false);
        }
      }
    }
    clear_sinks(m, f4);
    clear_sinks(m, f4b);
    return;
  }
#endif
  for (int p = 0; p < n_passes; ++p) {
    start_half(p, 0);
    half(0);
    start_half(p, 1);
    half(1);
    cut();
    finish_runs(p, top.half_early[0], f4);
    finish_runs(p, top.half_early[1], f4b);
    finish_runs(p, top.half_late[0], nullptr);
    finish_runs(p, top.half_late[1], nullptr);
  }
  clear_sinks(m, f4);
  clear_sinks(m, f4b);
}

void partitioned_forces(const FaceModel& m, const Kernels& k, const Real* x, const Real* v, const Real* drive_target,
                        ForceBuffers& b, Real* f, Real* a) {
  const Real* xs[1] = {x};
  partitioned_passes(m, k, 1, xs, drive_target, b, [&](int, Real* f4, Real* f4b, Index lo, Index hi) {
    if (f4b)
      for (Index i = 0; i < 4 * (hi - lo); ++i) {
        f4[i] += f4b[i];
        f4b[i] = 0;
      }
    if (a) k.accel_out(m.node_inv_mass.data() + lo, m.node_damping.data() + lo, f4, v + 3 * lo, f + 3 * lo, a + 3 * lo,
                       hi - lo);
    else k.copy_out(f4, f + 3 * lo, hi - lo, false);
  });
}

}  // namespace

namespace detail {

ForceIsa best_force_isa() {
  static const ForceIsa best = detect_isa();
  return best;
}
ForceIsa active_force_isa() { return static_cast<ForceIsa>(isa_slot().load(std::memory_order_relaxed)); }
ForceIsa set_force_isa(ForceIsa isa) {
  const ForceIsa use = static_cast<int>(isa) <= static_cast<int>(best_force_isa()) ? isa : best_force_isa();
  isa_slot().store(static_cast<int>(use), std::memory_order_relaxed);
  return use;
}
const char* force_isa_name(ForceIsa isa) {
  switch (isa) {
    case ForceIsa::scalar: return "scalar";
    case ForceIsa::avx2: return "avx2";
    case ForceIsa::avx512: return "avx512";
  }
  return "?";
}

}  // namespace detail

const char* force_kernel_isa() { return detail::force_isa_name(detail::active_force_isa()); }

// =====================================================================================================
// Public force functions
// =====================================================================================================

void add_spring_forces_fast(const FaceModel& model, const Real* x, Real* f, ForceBuffers& b) {
  if (!model.force_layout.matches(model)) return add_spring_forces(model, x, f);
  const Kernels& k = kernels();
  fit(b, model);
  k.copy_in(x, b.x4.data(), model.n_nodes);
  run_all(k, model, 1, b);
  k.copy_out(b.f4.data(), f, model.n_nodes, true);
  clear_sinks(model, b.f4.data());
}

void add_volume_forces_fast(const FaceModel& model, const Real* x, Real* f, ForceBuffers& b) {
  if (!model.force_layout.matches(model)) return add_volume_forces(model, x, f);
  const Kernels& k = kernels();
  fit(b, model);
  k.copy_in(x, b.x4.data(), model.n_nodes);
  run_all(k, model, 2, b);
  k.copy_out(b.f4.data(), f, model.n_nodes, true);
  clear_sinks(model, b.f4.data());
}

Real element_volume(const VolumeElement& e, const Real* x) {
  Vec3 p[6], g[6];
  for (int a = 0; a < e.n_nodes; ++a) p[a] = at(x, e.node[a]);
  return e.n_nodes == 4 ? volume::tet(p, g) : volume::prism(p, g);
}

void add_volume_forces(const FaceModel& model, const Real* x, Real* f) {
  for (const VolumeElement& e : model.volumes) {
    // E = k_v (V - V0)^2 / (2 |V0|)  =>  q_i = k_v (V - V0) / |V0| * dV/dx_i, applied as -q_i
    Vec3 p[6], g[6];
    for (int a = 0; a < e.n_nodes; ++a) p[a] = at(x, e.node[a]);
    const Real v = e.n_nodes == 4 ? volume::tet(p, g) : volume::prism(p, g);
    const Real s = -e.stiffness * (v - e.rest_volume) / std::abs(e.rest_volume);
    for (int a = 0; a < e.n_nodes; ++a) add_at(f, e.node[a], s * g[a]);
  }
}

void add_drive_forces(const FaceModel& model, const Real* x, const Real* target, Real* f) {
  const Index n = static_cast<Index>(model.drives.size());
  for (Index d = 0; d < n; ++d) {
    const DriveNode& dn = model.drives[d];
    const Index i = 3 * dn.node;
    f[i] += dn.stiffness * (target[3 * d] - x[i]);
    f[i + 1] += dn.stiffness * (target[3 * d + 1] - x[i + 1]);
    f[i + 2] += dn.stiffness * (target[3 * d + 2] - x[i + 2]);
  }
}

void add_contact_forces(const FaceModel& model, const Real* x, Real* f) {
  contact_forces<3>(model, x, f, -1);
  lid_forces<3>(model, x, f, -1);
}

Real contact_energy(const FaceModel& model, const Real* x) {
  Real energy = 0;
  for (std::size_t c = 0; c < model.contact_nodes.size(); ++c) {
    const Eyeball& ball = model.contact_ball[model.contact_node_ball[c]];
    const Real gap = ball.radius - (at(x, model.contact_nodes[c]) - ball.centre).norm();
    if (gap > 0) energy += 0.5 * model.contact_stiffness * gap * gap;
  }
  for (std::size_t p = 0; p < model.lid_pairs.size(); ++p) {
    const Real g = (at(x, model.lid_pairs[p][0]) - at(x, model.lid_pairs[p][1])).dot(model.lid_pair_dir[p]);
    if (g < model.lid_gap) energy += 0.5 * model.contact_stiffness * (model.lid_gap - g) * (model.lid_gap - g);
  }
  return energy;
}

void static_forces(const FaceModel& model, const Real* x, const Real* drive_target, Real* f, ForceBuffers& buffers) {
  if (model.force_layout.matches(model)) {
    const Kernels& k = kernels();
    fit(buffers, model);
    if (!model.force_layout.parts.empty()) return partitioned_forces(model, k, x, nullptr, drive_target, buffers, f, nullptr);
    static_forces_f4(model, k, x, drive_target, buffers);
    k.copy_out(buffers.f4.data(), f, model.n_nodes, false);
    clear_sinks(model, buffers.f4.data());
    return;
  }
  // hand-built model without a layout: the plain loops
  const Index n3 = 3 * model.n_nodes;
  if (model.has_gravity) {
    for (Index n = 0; n < model.n_nodes; ++n) {
      const Real m = model.node_mass[n];
      f[3 * n] = m * model.gravity.x();
      f[3 * n + 1] = m * model.gravity.y();
      f[3 * n + 2] = m * model.gravity.z();
    }
  } else {
    for (Index k = 0; k < n3; ++k) f[k] = 0;
  }
  add_spring_forces(model, x, f);
  if (model.has_volume()) add_volume_forces(model, x, f);
  if (model.has_drives()) add_drive_forces(model, x, drive_target, f);
  if (model.has_eye_contact()) add_contact_forces(model, x, f);
}

void eval_acceleration(const FaceModel& model, const Real* x, const Real* v, const Real* drive_target, Real* f,
                       ForceBuffers& buffers, Real* a) {
  if (model.force_layout.matches(model)) {
    // static forces into f4, then f and a in one pass
    const Kernels& k = kernels();
    fit(buffers, model);
    if (!model.force_layout.parts.empty()) return partitioned_forces(model, k, x, v, drive_target, buffers, f, a);
    static_forces_f4(model, k, x, drive_target, buffers);
    k.accel_out(model.node_inv_mass.data(), model.node_damping.data(), buffers.f4.data(), v, f, a, model.n_nodes);
    clear_sinks(model, buffers.f4.data());
    return;
  }
  static_forces(model, x, drive_target, f, buffers);
  // a_i = (f_i - gamma_i v_i) / m_i; fixed nodes have inv_mass 0 and stay still
  const Real* __restrict inv_m = model.node_inv_mass.data();
  const Real* __restrict gamma = model.node_damping.data();
  for (Index n = 0; n < model.n_nodes; ++n) {
    const Real w = inv_m[n], g = gamma[n];
    a[3 * n] = w * (f[3 * n] - g * v[3 * n]);
    a[3 * n + 1] = w * (f[3 * n + 1] - g * v[3 * n + 1]);
    a[3 * n + 2] = w * (f[3 * n + 2] - g * v[3 * n + 2]);
  }
}

namespace detail {

bool rk2_midpoint_fused(const FaceModel& m, Real h, Real* x, Real* v, const Real* drive_target, Real* v1,
                        ForceBuffers& b) {
  if (!m.force_layout.matches(m) || !m.force_layout.parts.empty()) return false;
  const Kernels& k = kernels();
  fit(b, m);
  const Real* inv_m = m.node_inv_mass.data();
  const Real* gamma = m.node_damping.data();
  static_forces_f4(m, k, x, drive_target, b);  // at (x, v)
  k.rk2_first(inv_m, gamma, b.f4.data(), nullptr, x, v, b.x4.data(), v1, 0.5 * h, m.n_nodes);
  clear_sinks(m, b.f4.data());
  layout_forces_f4(m, k, drive_target, b);  // at the midpoint, which rk2_first left in x4
  k.rk2_second(inv_m, gamma, b.f4.data(), nullptr, v1, x, v, h, m.n_nodes);
  clear_sinks(m, b.f4.data());
  return true;
}

bool rk2_midpoint_partitioned(const FaceModel& m, Real h, Real* x, Real* v, const Real* drive_target, Real* v1,
                              ForceBuffers& b) {
  if (!m.force_layout.matches(m) || m.force_layout.parts.empty()) return false;
  const Kernels& k = kernels();
  fit(b, m);
  const Real* xs[2] = {x, nullptr};  // the second pass's positions: written into x4 by the first's output
  const Real* inv_m = m.node_inv_mass.data();
  const Real* gamma = m.node_damping.data();
  Real* x4 = b.x4.data();
  partitioned_passes(m, k, 2, xs, drive_target, b, [&](int pass, Real* f4, Real* f4b, Index lo, Index hi) {
    if (pass == 0)
      k.rk2_first(inv_m + lo, gamma + lo, f4, f4b, x + 3 * lo, v + 3 * lo, x4 + 4 * lo, v1 + 3 * lo, 0.5 * h, hi - lo);
    else k.rk2_second(inv_m + lo, gamma + lo, f4, f4b, v1 + 3 * lo, x + 3 * lo, v + 3 * lo, h, hi - lo);
  });
  return true;
}

}  // namespace detail

Real potential_energy(const FaceModel& model, const Real* x, const Real* drive_target) {
  Real energy = 0;
  for (Index k = 0; k < model.n_springs; ++k) {
    const Real len = (at(x, model.spring_j[k]) - at(x, model.spring_i[k])).norm();
    const Real e = len - model.spring_rest[k], knee = model.spring_knee[k];
    const Real a = model.spring_alpha[k], b = model.spring_beta[k];
    if (e <= knee) energy += 0.5 * a * e * e;
    else if (model.spring_law == SpringLaw::paper) energy += 0.5 * a * knee * knee + 0.5 * b * (e * e - knee * knee);
    else energy += 0.5 * a * knee * knee + a * knee * (e - knee) + 0.5 * b * (e - knee) * (e - knee);
  }
  for (const VolumeElement& e : model.volumes) {
    const Real dv = element_volume(e, x) - e.rest_volume;
    energy += 0.5 * e.stiffness * dv * dv / std::abs(e.rest_volume);
  }
  for (std::size_t d = 0; d < model.drives.size(); ++d)
    energy += 0.5 * model.drives[d].stiffness * (at(x, model.drives[d].node) - at(drive_target, static_cast<Index>(d))).squaredNorm();
  if (model.has_gravity)
    for (Index n = 0; n < model.n_nodes; ++n) energy -= model.node_mass[n] * model.gravity.dot(at(x, n));
  if (model.has_eye_contact()) energy += contact_energy(model, x);
  return energy;
}

Real kinetic_energy(const FaceModel& model, const Real* v) {
  Real e = 0;
  for (Index n = 0; n < model.n_nodes; ++n) e += 0.5 * model.node_mass[n] * at(v, n).squaredNorm();
  return e;
}

}  // namespace physface
