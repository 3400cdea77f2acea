// Cell, volume-element and spring-law math shared by every SIMD width (private to
// src/sim/forces.cpp).
//
// NO include guard on purpose: forces.cpp includes this file once per instruction set, inside a
// namespace and a `#pragma GCC target` region that first defines
//   W                       elements per pack (1, 4 or 8)
//   P                       a pack of W doubles with + - * / and fmadd, fmsub, sqrt, max, load
//   V3                      struct { P x, y, z; }: W vectors in structure-of-arrays form
//   Nodes load_nodes(x4, o)          the W nodes at offsets o[0..W) of an AoS4 buffer, as loaded
//   V3 rel(x4, o, const Nodes& base) x4[o[k]] - base[k] for the W elements, transposed to SoA
//   void scatter_add(f4, g, o)       f4[o[k]] += g[k] (W AoS4 updates, in element order)
//   P sqrt(P), P operator/(P, P), P max(P, P), P select_pos(c, a, b)   (c > 0 ? a : b per lane)
//   P rsqrt(P)                       1 / sqrt(x) to full double precision (x > 0)
//   P fnmadd(a, b, c)                c - a * b
// so the element math below is written once and compiled for AVX-512, AVX2 and plain scalar code.
// Helpers are PHYSFACE_KERNEL_INLINE (always_inline): left to itself g++ calls the larger ones and
// passes the packs through memory.

PHYSFACE_KERNEL_INLINE V3 operator+(const V3& a, const V3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
PHYSFACE_KERNEL_INLINE V3 operator-(const V3& a, const V3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
PHYSFACE_KERNEL_INLINE V3 operator-(const V3& a) { return {P(0.0) - a.x, P(0.0) - a.y, P(0.0) - a.z}; }
PHYSFACE_KERNEL_INLINE V3 operator*(P s, const V3& a) { return {s * a.x, s * a.y, s * a.z}; }
PHYSFACE_KERNEL_INLINE V3 cross(const V3& a, const V3& b) {
  return {fmsub(a.y, b.z, a.z * b.y), fmsub(a.z, b.x, a.x * b.z), fmsub(a.x, b.y, a.y * b.x)};
}
PHYSFACE_KERNEL_INLINE P dot(const V3& a, const V3& b) { return fmadd(a.z, b.z, fmadd(a.y, b.y, a.x * b.x)); }
PHYSFACE_KERNEL_INLINE V3 fmadd(P s, const V3& a, const V3& b) {
  return {fmadd(s, a.x, b.x), fmadd(s, a.y, b.y), fmadd(s, a.z, b.z)};
}
PHYSFACE_KERNEL_INLINE V3 fnmadd(P s, const V3& a, const V3& b) {
  return {fnmadd(s, a.x, b.x), fnmadd(s, a.y, b.y), fnmadd(s, a.z, b.z)};
}

// Tetrahedron (a, b, c, d) with e = (b-a, c-a, d-a): returns 6V = e_b . (e_c x e_d); the gradients
// of 6V for b, c, d are the three cross products (a gets minus their sum). The force on node n is
// -k/|V0| (V - V0) dV/dx_n = scale * (6V - 6V0) * grad_n(6V), scale = -k / (36 |V0|).
PHYSFACE_KERNEL_INLINE P tet_grad(const V3& ab, const V3& ac, const V3& ad, V3& gb, V3& gc, V3& gd) {
  gb = cross(ac, ad), gc = cross(ad, ab), gd = cross(ab, ac);
  return dot(ab, gb);
}

// Prism (p0 p1 p2 | p3 p4 p5) as in volume::prism: the polyhedron bounded by the two triangles and
// the three side quads fanned from their centroids. Relative to p0 (P0 = 0), each quad
// (q0 q1 q2 q3) adds m.A to 6V, m its centroid and A = (q2 - q0) x (q3 - q1) its vector area, and
// grad(6V) gains A/4 - d13 x m at q0, A/4 + d02 x m at q1, A/4 + d13 x m at q2 and A/4 - d02 x m
// at q3 (d02 = q2 - q0, d13 = q3 - q1). The bottom triangle (3 5 4) adds P3.(P5 x P4) and the
// gradients P5 x P4, P3 x P5, P4 x P3 at nodes 3, 4, 5; the top triangle adds nothing with P0 = 0.
// Node 0's gradient is minus the sum of the others (translation invariance). Returns 6V and the
// gradients of 6V at nodes 1..5: twelve cross products and no per-face temporaries.
PHYSFACE_KERNEL_INLINE P prism_grad(const V3& P1, const V3& P2, const V3& P3, const V3& P4, const V3& P5, V3* g) {
  const P quarter(0.25);
  // quad (1 0 3 4): d02 = P3 - P1, d13 = P4
  const V3 m1 = quarter * ((P1 + P3) + P4), d1 = P3 - P1;
  const V3 A1 = cross(d1, P4), u1 = cross(P4, m1), w1 = cross(d1, m1);
  // quad (2 1 4 5): d02 = P4 - P2, d13 = P5 - P1
  const V3 m2 = quarter * ((P1 + P2) + (P4 + P5)), d02 = P4 - P2, d13 = P5 - P1;
  const V3 A2 = cross(d02, d13), u2 = cross(d13, m2), w2 = cross(d02, m2);
  // quad (0 2 5 3): d02 = P5, d13 = P3 - P2
  const V3 m3 = quarter * ((P2 + P5) + P3), d3 = P3 - P2;
  const V3 A3 = cross(P5, d3), u3 = cross(d3, m3), w3 = cross(P5, m3);
  // bottom triangle (3 5 4)
  const V3 b3 = cross(P5, P4);
  const V3 A12 = A1 + A2, A23 = A2 + A3;
  g[0] = fmadd(quarter, A12, w2 - u1);                    // node 1: quads 1, 2
  g[1] = fmadd(quarter, A23, w3 - u2);                    // node 2: quads 2, 3
  g[2] = fmadd(quarter, A1 + A3, (u1 - w3) + b3);         // node 3: quads 1, 3, bottom
  g[3] = fmadd(quarter, A12, (u2 - w1) + cross(P3, P5));  // node 4: quads 1, 2, bottom
  g[4] = fmadd(quarter, A23, (u3 - w2) + cross(P4, P3));  // node 5: quads 2, 3, bottom
  return (dot(m1, A1) + dot(m2, A2)) + (dot(m3, A3) + dot(P3, b3));
}

// Spring force factor s = tension / length for W springs with vectors r (first end to second):
// the first end feels +s r, the second -s r (eq. 1, 3). Coincident ends have r = 0, so the huge
// quotient still gives a zero force, as in the reference.
template <bool Paper>
PHYSFACE_KERNEL_INLINE P spring_factor(const V3& r, P rest, P alpha, P beta, P knee) {
  const P len2 = max(dot(r, r), P(1e-300)), inv_len = rsqrt(len2);
  const P e = fmsub(len2, inv_len, rest), over = e - knee;
  // eq. 3 as alpha e plus the large-strain excess past the knee: (beta - alpha)(e - knee) on the
  // continuous law, (beta - alpha) e on the paper's (fewer operations than two branches and a blend)
  if constexpr (Paper) return (select_pos(over, beta, alpha) * e) * inv_len;
  else return fmadd(beta - alpha, max(over, P(0.0)), alpha * e) * inv_len;
}

inline void tet_kernel(const ForceLayout& L, const Real* __restrict x4, Real* __restrict f4) {
  const Index n = L.tet_slots;
  const std::uint32_t* o = L.tet_o.data();
  for (Index e = 0; e < n; e += W) {
    const std::uint32_t *o0 = o + e, *o1 = o + n + e, *o2 = o + 2 * n + e, *o3 = o + 3 * n + e;
    const Nodes a = load_nodes(x4, o0);
    const V3 ab = rel(x4, o1, a), ac = rel(x4, o2, a), ad = rel(x4, o3, a);
    V3 gb, gc, gd;
    const P v6 = tet_grad(ab, ac, ad, gb, gc, gd);
    const P s = load(L.tet_scale.data() + e) * (v6 - load(L.tet_rest6.data() + e));
    const V3 fb = s * gb, fc = s * gc, fd = s * gd;
    scatter_add(f4, -((fb + fc) + fd), o0);
    scatter_add(f4, fb, o1);
    scatter_add(f4, fc, o2);
    scatter_add(f4, fd, o3);
  }
}

inline void prism_kernel(const ForceLayout& L, const Real* __restrict x4, Real* __restrict f4) {
  const Index n = L.prism_slots;
  const std::uint32_t* o = L.prism_o.data();
  for (Index e = 0; e < n; e += W) {
    const std::uint32_t* on[6];
    for (int a = 0; a < 6; ++a) on[a] = o + a * n + e;
    const Nodes base = load_nodes(x4, on[0]);
    V3 g[5];
    const P v6 = prism_grad(rel(x4, on[1], base), rel(x4, on[2], base), rel(x4, on[3], base),
                            rel(x4, on[4], base), rel(x4, on[5], base), g);
    const P s = load(L.prism_scale.data() + e) * (v6 - load(L.prism_rest6.data() + e));
    V3 sum = s * g[0];
    scatter_add(f4, sum, on[1]);
    for (int a = 1; a < 5; ++a) {
      const V3 fa = s * g[a];
      sum = sum + fa;
      scatter_add(f4, fa, on[a + 1]);
    }
    scatter_add(f4, -sum, on[0]);
  }
}

// Spring of a cell from d to the node at d + r (parameter rows at q, q + B, ...): d feels +s r, the
// other end -s r, added into fd and fx. An edge slot of rest length 0 is inert (no cell holds a real
// edge of rest length 0): its factor is 0, decided from the rest length the kernel loads anyway
// rather than from a flag row (see ForceLayout::cell_param).
template <bool Paper>
PHYSFACE_KERNEL_INLINE P cell_factor(const ForceLayout& L, const Real* __restrict q, int k, const V3& r) {
  constexpr Index B = ForceLayout::kBlock;
  const P rest = load(q + k * B);
  const P s = spring_factor<Paper>(r, rest, P(L.cell_alpha[k]), P(L.cell_beta[k]), P(L.cell_knee_ratio[k]) * rest);
  return k >= 6 ? select_pos(rest, s, P(0.0)) : s;
}
template <bool Paper>
PHYSFACE_KERNEL_INLINE void cell_spring(const ForceLayout& L, const Real* __restrict q, int k, const V3& r, V3& fd,
                                        V3& fx) {
  const P s = cell_factor<Paper>(L, q, k, r);
  fd = fmadd(s, r, fd);
  fx = fnmadd(s, r, fx);
}

// Cells of the trilayer lattice: a tetrahedron (a, b, c, d), the prism (a, b, c, fa, fb, fc) under
// the same triangle, the six springs d-a, d-b, d-c, d-fa, d-fb, d-fc and up to three springs
// along the triangle's edges a-b, b-c, c-a. Their seven nodes are gathered and scattered once
// instead of up to 40 times. Node a's force is minus the sum of the others
// (springs and volume terms are translation invariant). The order below keeps few packs live
// (b and c are scattered as soon as they are complete). Parts: 1 springs, 2 volume terms, 3 both.
// (Prefetch: the next pack's seven nodes' lines in x4 and f4 are requested first, see
// ForceLayout::prefetch_cells; it changes no result.)
template <bool Paper, int Parts, bool Prefetch>
inline void cell_kernel(const ForceLayout& L, const Real* __restrict x4, Real* __restrict f4) {
  constexpr bool kSprings = (Parts & 1) != 0, kVolume = (Parts & 2) != 0;
  constexpr Index B = ForceLayout::kBlock, R = ForceLayout::kCellRows;
  static_assert(B % W == 0, "a pack of W cells lies within one stored block");
  for (Index e = 0; e < L.cell_slots; e += W) {
    // one block of B cells: node slot s at o + s B, parameter row r at q + r B
    const std::uint32_t* o = L.cell_o.data() + e / B * 7 * B + e % B;
    const Real* q = L.cell_param.data() + e / B * R * B + e % B;
    if constexpr (Prefetch) {
      if (e + W < L.cell_slots) {
        const Index n = e + W;
        const std::uint32_t* on = L.cell_o.data() + n / B * 7 * B + n % B;
        for (int s = 0; s < 7; ++s)
          for (int k = 0; k < W; ++k) {
            _mm_prefetch(reinterpret_cast<const char*>(x4 + on[s * B + k]), _MM_HINT_T0);
            _mm_prefetch(reinterpret_cast<const char*>(f4 + on[s * B + k]), _MM_HINT_T0);
          }
      }
    }
    const std::uint32_t *oa = o, *ob = o + B, *oc = o + 2 * B, *od = o + 3 * B;
    const std::uint32_t *o4 = o + 4 * B, *o5 = o + 5 * B, *o6 = o + 6 * B;
    const Nodes base = load_nodes(x4, oa);
    const V3 Rb = rel(x4, ob, base), Rc = rel(x4, oc, base), Rd = rel(x4, od, base);
    const V3 zero{P(0.0), P(0.0), P(0.0)};
    V3 fb = zero, fc = zero, fd = zero, sum = zero;
    if constexpr (kVolume) {  // tetrahedron (a, b, c, d)
      V3 gb, gc, gd;
      const P v6 = tet_grad(Rb, Rc, Rd, gb, gc, gd);
      const P s = load(q + 9 * B) * (v6 - load(q + 10 * B));
      fb = s * gb, fc = s * gc, fd = s * gd;
    }
    if constexpr (kSprings) {  // d-a, d-b, d-c (a's share comes from the sum at the end)
      fd = fnmadd(cell_factor<Paper>(L, q, 0, Rd), Rd, fd);  // r = a - d = -Rd
      cell_spring<Paper>(L, q, 1, Rb - Rd, fd, fb);
      cell_spring<Paper>(L, q, 2, Rc - Rd, fd, fc);
      // the triangle's edges a-b, b-c, c-a (slots of edges another cell holds are inert)
      fb = fnmadd(cell_factor<Paper>(L, q, 6, Rb), Rb, fb);
      cell_spring<Paper>(L, q, 7, Rc - Rb, fb, fc);
      fc = fnmadd(cell_factor<Paper>(L, q, 8, Rc), Rc, fc);  // r = a - c = -Rc
    }
    const V3 R4 = rel(x4, o4, base), R5 = rel(x4, o5, base), R6 = rel(x4, o6, base);
    V3 f4v = zero, f5 = zero, f6 = zero;
    if constexpr (kVolume) {  // prism (a, b, c, fa, fb, fc)
      V3 g[5];
      const P v6 = prism_grad(Rb, Rc, R4, R5, R6, g);
      const P s = load(q + 11 * B) * (v6 - load(q + 12 * B));
      fb = fmadd(s, g[0], fb), fc = fmadd(s, g[1], fc);
      f4v = s * g[2], f5 = s * g[3], f6 = s * g[4];
    }
    scatter_add(f4, fb, ob);
    scatter_add(f4, fc, oc);
    sum = fb + fc;
    if constexpr (kSprings) {  // d-fa, d-fb, d-fc
      cell_spring<Paper>(L, q, 3, R4 - Rd, fd, f4v);
      cell_spring<Paper>(L, q, 4, R5 - Rd, fd, f5);
      cell_spring<Paper>(L, q, 5, R6 - Rd, fd, f6);
    }
    scatter_add(f4, fd, od);
    scatter_add(f4, f4v, o4);
    scatter_add(f4, f5, o5);
    scatter_add(f4, f6, o6);
    scatter_add(f4, -((sum + fd) + ((f4v + f5) + f6)), oa);
  }
}

// Offset runs (see ForceLayout::runs): the positions of run_nodes into the window, every run's
// springs from contiguous loads (one accumulator for the runs' first ends, one for their second
// ends), then both added back into f4 and cleared. Besides the helpers above this needs
//   P loadu(p), void storeu(p, P)      unaligned loads and stores of W doubles
//   V3 soa_nodes(x4, v)                 nodes v .. v + W - 1 of an AoS4 buffer, transposed
//   P only_on(on, s, f)                 f where bit s % 8 of on[s / 8] is set, else 0
// g added to nodes v .. v + W - 1 of an AoS4 buffer
PHYSFACE_KERNEL_INLINE void add_nodes(Real* f4, Index v, const V3& g) {
  std::uint32_t o[W];
  for (int k = 0; k < W; ++k) o[k] = static_cast<std::uint32_t>(4 * (v + k));
  scatter_add(f4, g, o);
}

template <bool Paper>
inline void run_kernel(const ForceLayout& L, const Real* __restrict x4, Real* __restrict f4, Real* __restrict soa) {
  const Index S = L.run_stride(), wlo = L.run_window_lo;
  Real* const X[3] = {soa, soa + S, soa + 2 * S};
  Real* const A[3] = {soa + 3 * S, soa + 4 * S, soa + 5 * S};
  Real* const Bf[3] = {soa + 6 * S, soa + 7 * S, soa + 8 * S};
  const Index n_ranges = static_cast<Index>(L.run_nodes.size());
  for (Index q = 0; q < n_ranges; q += 2) {
    Index v = L.run_nodes[q];
    const Index hi = L.run_nodes[q + 1];
    for (; v + W <= hi; v += W) {
      const V3 p = soa_nodes(x4, v);
      storeu(X[0] + (v - wlo), p.x), storeu(X[1] + (v - wlo), p.y), storeu(X[2] + (v - wlo), p.z);
    }
    for (; v < hi; ++v)
      for (int c = 0; c < 3; ++c) X[c][v - wlo] = x4[4 * v + c];
  }
  for (const ForceLayout::OffsetRun& r : L.runs) {
    const Real *xi = X[0] + r.lo, *yi = X[1] + r.lo, *zi = X[2] + r.lo;
    const Real *xj = xi + r.d, *yj = yi + r.d, *zj = zi + r.d;
    Real *ax = A[0] + r.lo, *ay = A[1] + r.lo, *az = A[2] + r.lo;
    Real *bx = Bf[0] + r.lo + r.d, *by = Bf[1] + r.lo + r.d, *bz = Bf[2] + r.lo + r.d;
    const Real* rest = L.run_rest.data() + r.first_slot;
    const std::uint8_t* on = L.run_on.data() + r.first_slot / ForceLayout::kBlock;
    const P alpha(L.class_alpha[r.cls]), beta(L.class_beta[r.cls]), ratio(L.class_knee_ratio[r.cls]);
    // software-pipelined: the next pack's factor is computed before this pack's stores (the
    // reciprocal square root's chain is long); the layout holds one inert pack past the last run
    auto pack = [&](Index s, V3& d, P& f) PHYSFACE_KERNEL_INLINE_LAMBDA {
      d = V3{loadu(xj + s) - loadu(xi + s), loadu(yj + s) - loadu(yi + s), loadu(zj + s) - loadu(zi + s)};
      const P rl = load(rest + s);
      f = only_on(on, s, spring_factor<Paper>(d, rl, alpha, beta, ratio * rl));
    };
    V3 d;
    P f;
    pack(0, d, f);
    for (Index s = 0; s < r.slots; s += W) {
      V3 dn;
      P fn;
      pack(s + W, dn, fn);
      storeu(ax + s, fmadd(f, d.x, loadu(ax + s)));
      storeu(ay + s, fmadd(f, d.y, loadu(ay + s)));
      storeu(az + s, fmadd(f, d.z, loadu(az + s)));
      storeu(bx + s, fnmadd(f, d.x, loadu(bx + s)));
      storeu(by + s, fnmadd(f, d.y, loadu(by + s)));
      storeu(bz + s, fnmadd(f, d.z, loadu(bz + s)));
      d = dn, f = fn;
    }
  }
  const P zero(0.0);
  for (Index q = 0; q < n_ranges; q += 2) {
    Index v = L.run_nodes[q];
    const Index hi = L.run_nodes[q + 1];
    for (; v + W <= hi; v += W) {
      const Index w = v - wlo;
      add_nodes(f4, v, V3{loadu(A[0] + w) + loadu(Bf[0] + w), loadu(A[1] + w) + loadu(Bf[1] + w),
                          loadu(A[2] + w) + loadu(Bf[2] + w)});
      for (int c = 0; c < 3; ++c) storeu(A[c] + w, zero), storeu(Bf[c] + w, zero);
    }
    for (; v < hi; ++v)
      for (int c = 0; c < 3; ++c) {
        f4[4 * v + c] += A[c][v - wlo] + Bf[c][v - wlo];
        A[c][v - wlo] = Bf[c][v - wlo] = 0;
      }
  }
}
