// Volume-element kernels shared by every SIMD width (private to src/sim/forces.cpp).
//
// NO include guard on purpose: forces.cpp includes this file once per instruction set, inside a
// namespace and a `#pragma GCC target` region that first defines
//   W                       elements per pack (1, 4 or 8)
//   P                       a pack of W doubles with + - * / and fmadd, fmsub, sqrt, max, load
//   V3                      struct { P x, y, z; }: W vectors in structure-of-arrays form
//   Nodes load_nodes(x4, o)          the W nodes at offsets o[0..W) of an AoS4 buffer, as loaded
//   V3 rel(x4, o, const Nodes& base) x4[o[k]] - base[k] for the W elements, transposed to SoA
//   void scatter_add(f4, g, o)       f4[o[k]] += g[k] (W AoS4 updates, in element order)
// so the element math below is written once and compiled for AVX-512, AVX2 and plain scalar code.

inline V3 operator+(const V3& a, const V3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3 operator-(const V3& a, const V3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V3 operator-(const V3& a) { return {P(0.0) - a.x, P(0.0) - a.y, P(0.0) - a.z}; }
inline V3 operator*(P s, const V3& a) { return {s * a.x, s * a.y, s * a.z}; }
inline V3 cross(const V3& a, const V3& b) {
  return {fmsub(a.y, b.z, a.z * b.y), fmsub(a.z, b.x, a.x * b.z), fmsub(a.x, b.y, a.y * b.x)};
}
inline P dot(const V3& a, const V3& b) { return fmadd(a.z, b.z, fmadd(a.y, b.y, a.x * b.x)); }

// Tetrahedra (a, b, c, d). With e = (b-a, c-a, d-a): 6V = e_b . (e_c x e_d) and grad(6V) for b, c, d
// are the three cross products; a gets minus their sum. The force on node n is
// -k/|V0| (V - V0) dV/dx_n = scale * (6V - 6V0) * grad_n(6V), scale = -k / (36 |V0|).
inline void tet_kernel(const ForceLayout& L, const Real* __restrict x4, Real* __restrict f4) {
  const Index n = L.tet_slots;
  const std::uint32_t* o = L.tet_o.data();
  for (Index e = 0; e < n; e += W) {
    const std::uint32_t *o0 = o + e, *o1 = o + n + e, *o2 = o + 2 * n + e, *o3 = o + 3 * n + e;
    const Nodes a = load_nodes(x4, o0);
    const V3 ab = rel(x4, o1, a), ac = rel(x4, o2, a), ad = rel(x4, o3, a);
    const V3 gb = cross(ac, ad), gc = cross(ad, ab), gd = cross(ab, ac);
    const P s = load(L.tet_scale.data() + e) * (dot(ab, gb) - load(L.tet_rest6.data() + e));
    const V3 fb = s * gb, fc = s * gc, fd = s * gd;
    scatter_add(f4, -((fb + fc) + fd), o0);
    scatter_add(f4, fb, o1);
    scatter_add(f4, fc, o2);
    scatter_add(f4, fd, o3);
  }
}

// Prisms (a0 a1 a2 b0 b1 b2) = tetrahedra (a0 a1 a2 b0) + (a1 a2 b0 b1) + (a2 b0 b1 b2), as in
// element_volume, but summed in closed form. With A1 = a1 - a0, A2, B0, B1, B2 likewise,
// D = A2 - B0 and E = B2 - A1:
//   6V = A1.(D x B1) + A2.(B0 x B2) - D.(B1 x B2)
//   grad_a1 = D x B1, grad_a2 = E x B1 + B0 x B2, grad_b1 = D x E, grad_b2 = A2 x B0 - D x B1,
//   -grad_a0 = A2 x B0 + B0 x A1 + A1 x A2 (only the first tetrahedron holds a0), and grad_b0
//   follows from translation invariance (the six gradients sum to zero).
// Eight cross products instead of nine plus the per-tetrahedron bookkeeping.
inline void prism_kernel(const ForceLayout& L, const Real* __restrict x4, Real* __restrict f4) {
  const Index n = L.prism_slots;
  const std::uint32_t* o = L.prism_o.data();
  for (Index e = 0; e < n; e += W) {
    const std::uint32_t *o0 = o + e, *o1 = o + n + e, *o2 = o + 2 * n + e;
    const std::uint32_t *o3 = o + 3 * n + e, *o4 = o + 4 * n + e, *o5 = o + 5 * n + e;
    const Nodes a0 = load_nodes(x4, o0);
    const V3 A1 = rel(x4, o1, a0), A2 = rel(x4, o2, a0), B0 = rel(x4, o3, a0);
    const V3 B1 = rel(x4, o4, a0), B2 = rel(x4, o5, a0);
    const V3 D = A2 - B0, E = B2 - A1;
    const V3 X = cross(D, B1), Y = cross(A2, B0), U = cross(B0, B2);
    const V3 g_a1 = X, g_a2 = cross(E, B1) + U, g_b1 = cross(D, E), g_b2 = Y - X;
    const V3 minus_g_a0 = Y + (cross(B0, A1) + cross(A1, A2));
    const V3 g_b0 = minus_g_a0 - ((g_a1 + g_a2) + (g_b1 + g_b2));
    const P v6 = (dot(A1, X) + dot(A2, U)) - dot(D, cross(B1, B2));
    const P s = load(L.prism_scale.data() + e) * (v6 - load(L.prism_rest6.data() + e));
    scatter_add(f4, -(s * minus_g_a0), o0);
    scatter_add(f4, s * g_a1, o1);
    scatter_add(f4, s * g_a2, o2);
    scatter_add(f4, s * g_b0, o3);
    scatter_add(f4, s * g_b1, o4);
    scatter_add(f4, s * g_b2, o5);
  }
}
