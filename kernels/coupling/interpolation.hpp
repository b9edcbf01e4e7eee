// Cell-to-grain interpolation on the staggered grid: trilinear between the eight nearest points
// where a quantity lives (grid.hpp: u on x faces, v on y faces, w on z faces, scalars at centres),
// in physical coordinates on the stretched y grid, so it reproduces any field linear in x, y and z
// exactly. Periodic axes wrap the indices. Along y a sampler either uses the ghost layer (the
// velocities, whose ghosts carry the wall conditions: the interpolated tangential velocity is
// exactly zero on a no-slip wall) or holds the value of the first and last interior point
// (derived fields without ghosts).
#pragma once

#include "base/vec3.hpp"
#include "kernels/coupling/filter.hpp"
#include "kernels/fluid/grid.hpp"

namespace barchan::kernels::coupling {

// Where a quantity lives along each axis: on the faces normal to that axis or at the centres.
struct Stagger {
  bool x_face = false, y_face = false, z_face = false;
};
inline constexpr Stagger at_centres{false, false, false};
inline constexpr Stagger on_u_faces{true, false, false};
inline constexpr Stagger on_v_faces{false, true, false};
inline constexpr Stagger on_w_faces{false, false, true};

// The two neighbours along an axis and the fraction of the way from the first to the second.
struct Bracket {
  int lo, hi;
  real t;
};

// Uniform periodic axis, points at (m - shift) d for m = 1..n (shift 0: faces, 1/2: centres).
KOKKOS_INLINE_FUNCTION Bracket periodic_bracket(real x, real d, real shift, int n) {
  const real s = x / d + shift;
  const real m = compat::math::floor(s);
  const int m0 = static_cast<int>(m);
  return {wrap_index(m0, n), wrap_index(m0 + 1, n), s - m};
}

// Stretched axis with points(first..last) increasing; beyond the end points the end value holds.
template <class Points>
KOKKOS_INLINE_FUNCTION Bracket stretched_bracket(real y, const Points& points, int first,
                                                 int last) {
  if (y <= points(first)) return {first, first + 1, 0};
  if (y >= points(last)) return {last - 1, last, 1};
  const int hi = upper_edge(points, first + 1, last, y);
  const real y0 = points(hi - 1), y1 = points(hi);
  return {hi - 1, hi, (y - y0) / (y1 - y0)};
}

// Every bracket a point needs, found once: along x and z for faces and centres, along y for
// faces, for centres with the ghost layer and for centres without it.
struct PointBrackets {
  Bracket x_face, x_centre, z_face, z_centre, y_face, y_centre_ghosts, y_centre;
};

KOKKOS_INLINE_FUNCTION PointBrackets brackets_at(const fluid::GridViews& g, const Vec3& p) {
  return {periodic_bracket(p.x, g.dx, 0, g.nx),
          periodic_bracket(p.x, g.dx, real(0.5), g.nx),
          periodic_bracket(p.z, g.dz, 0, g.nz),
          periodic_bracket(p.z, g.dz, real(0.5), g.nz),
          stretched_bracket(p.y, g.y_face, 0, g.ny),  // faces 0..ny are all real points
          stretched_bracket(p.y, g.y_centre, 0, g.ny + 1),
          stretched_bracket(p.y, g.y_centre, 1, g.ny)};
}

// Trilinear sample of `field(i, j, k)` at the point of `b`. with_y_ghosts: the field's y ghost
// layer is filled and is used below the first and above the last interior point.
template <class Field>
KOKKOS_INLINE_FUNCTION real sample(const Field& field, Stagger at, const PointBrackets& b,
                                   bool with_y_ghosts) {
  const Bracket& bx = at.x_face ? b.x_face : b.x_centre;
  const Bracket& bz = at.z_face ? b.z_face : b.z_centre;
  const Bracket& by = at.y_face ? b.y_face : (with_y_ghosts ? b.y_centre_ghosts : b.y_centre);
  const real wx[2] = {1 - bx.t, bx.t}, wy[2] = {1 - by.t, by.t}, wz[2] = {1 - bz.t, bz.t};
  const int ix[2] = {bx.lo, bx.hi}, iy[2] = {by.lo, by.hi}, iz[2] = {bz.lo, bz.hi};
  real value = 0;
  for (int a = 0; a < 2; ++a)
    for (int c = 0; c < 2; ++c)
      for (int n = 0; n < 2; ++n) value += wx[a] * wy[c] * wz[n] * field(ix[a], iy[c], iz[n]);
  return value;
}

template <class Field>
KOKKOS_INLINE_FUNCTION real sample(const Field& field, Stagger at, const fluid::GridViews& g,
                                   const Vec3& p, bool with_y_ghosts) {
  return sample(field, at, brackets_at(g, p), with_y_ghosts);
}

// A velocity-like field (three staggered components) at the point.
template <class Fields>
KOKKOS_INLINE_FUNCTION Vec3 sample_vector(const Fields& f, const PointBrackets& b,
                                          bool with_y_ghosts) {
  return {sample(f.u, on_u_faces, b, with_y_ghosts), sample(f.v, on_v_faces, b, with_y_ghosts),
          sample(f.w, on_w_faces, b, with_y_ghosts)};
}

template <class Fields>
KOKKOS_INLINE_FUNCTION Vec3 sample_vector(const Fields& f, const fluid::GridViews& g, const Vec3& p,
                                          bool with_y_ghosts) {
  return sample_vector(f, brackets_at(g, p), with_y_ghosts);
}

// The gradient of a cell-centred scalar (ghosts filled) on the faces: component a on the faces
// normal to a, the differences of the two cells either side.
struct FaceGradientX {
  View3D<real> f;
  real inv_dx;
  KOKKOS_INLINE_FUNCTION real operator()(int i, int j, int k) const {
    return (f(i + 1, j, k) - f(i, j, k)) * inv_dx;
  }
};
struct FaceGradientY {
  View3D<real> f;
  View1D<real> inv_dy_face;
  KOKKOS_INLINE_FUNCTION real operator()(int i, int j, int k) const {
    return (f(i, j + 1, k) - f(i, j, k)) * inv_dy_face(j);
  }
};
struct FaceGradientZ {
  View3D<real> f;
  real inv_dz;
  KOKKOS_INLINE_FUNCTION real operator()(int i, int j, int k) const {
    return (f(i, j, k + 1) - f(i, j, k)) * inv_dz;
  }
};

// grad f at the point: each component interpolated from the faces it lives on (v faces 0 and ny
// use the ghost cells, which for the pressure carry its zero normal gradient at the walls).
KOKKOS_INLINE_FUNCTION Vec3 sample_gradient(const View3D<real>& f, const fluid::GridViews& g,
                                            const PointBrackets& b) {
  return {sample(FaceGradientX{f, g.inv_dx}, on_u_faces, b, true),
          sample(FaceGradientY{f, g.inv_dy_face}, on_v_faces, b, true),
          sample(FaceGradientZ{f, g.inv_dz}, on_w_faces, b, true)};
}

KOKKOS_INLINE_FUNCTION Vec3 sample_gradient(const View3D<real>& f, const fluid::GridViews& g,
                                            const Vec3& p) {
  return sample_gradient(f, g, brackets_at(g, p));
}

}  // namespace barchan::kernels::coupling
