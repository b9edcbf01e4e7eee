// Grain-to-cell projection: each grain's volume and force spread over the control volumes its
// filter covers (filter.hpp), race-free through ScatterView (duplicated on host threads, atomic on
// devices). The solid volume goes to the cell centres; each force component to the faces of its
// velocity component, divided by the solver's own control volume of that face, so that the
// momentum the fluid receives, summed with the solver's volumes, is exactly minus what the grains
// lost.
//
// The v faces' control volumes are [y_centre(j), y_centre(j+1)] for faces 1..ny-1; the first and
// last also take the half cells at the walls ([0, y_centre(2)] and [y_centre(ny-1), ly]) so that
// their edges tile [0, ly] and every part of the kernel lands on a face that moves fluid.
#pragma once

#include "kernels/coupling/filter.hpp"
#include "kernels/dem/grains.hpp"
#include "kernels/fluid/grid.hpp"
#include "kernels/fluid/momentum.hpp"

#include <Kokkos_ScatterView.hpp>

namespace barchan::kernels::coupling {

// The grid as the projection sees it: the fluid grid, the v faces' control-volume edges
// (indices 0..ny-1), and the filter's half width per grain diameter (h = half_width * d).
struct FilterGrid {
  fluid::GridViews g;
  View1D<real> v_edges;
  real half_width = 1;
};

// The filter's weights of one grain along each axis for cells (centres) and for the faces normal
// to that axis.
struct GrainFilter {
  AxisWeights x_cells, x_faces, y_cells, y_faces, z_cells, z_faces;
};

// Adds a ScatterView's contributions into its target (Kokkos 3.4 takes the target by non-const
// reference; a View copy shares the data).
template <class Scatter>
void contribute_to(View3D<real> target, const Scatter& scatter) {
  Kokkos::Experimental::contribute(target, scatter);
}

// A ScatterView kept from call to call for one target field. On host-threaded backends a
// ScatterView holds a copy of its target per thread, which making one per call would allocate
// each time; kept, it is only reset. Made anew when the target is another field.
class KeptScatter {
 public:
  using Scatter = decltype(Kokkos::Experimental::create_scatter_view(View3D<real>()));
  // The scatter of `target`, its per-thread copies (if any) zeroed, ready to accumulate into it.
  Scatter& onto(const View3D<real>& target) {
    if (target.data() != target_.data() || target.span() != target_.span()) {
      target_ = target;
      scatter_ = Kokkos::Experimental::create_scatter_view(target);
    } else {
      scatter_.reset_except(target_);
    }
    return scatter_;
  }

 private:
  View3D<real> target_;
  Scatter scatter_;
};

// The scatters a projection uses, kept by its caller (the coupling) across calls, and the
// one-cell field a scatter without a target points at (never written), with scatters of its own
// so that a call without the solid fraction does not remake the solid fraction's.
struct ProjectionScatters {
  KeptScatter u, v, w, coefficient, solid;
  View3D<real> unused{"coupling::unused_target", 1, 1, 1};
  KeptScatter unused_coefficient, unused_solid;
};

KOKKOS_INLINE_FUNCTION real grain_volume(real r) {
  return real(4) / 3 * real(M_PI) * r * r * r;
}

// Adds value * wx wy wz / height(j) to the control volumes the weights cover (value already
// divided by the uniform dx dz), through a ScatterView access.
template <class Access>
KOKKOS_INLINE_FUNCTION void spread(Access& access, real value, const AxisWeights& wx,
                                   const AxisWeights& wy, const AxisWeights& wz,
                                   const View1D<real>& inv_height, const fluid::GridViews& g) {
  for (int a = 0; a < wx.count; ++a) {
    const int i = wrap_index(wx.first + a, g.nx);
    for (int b = 0; b < wy.count; ++b) {
      const int j = wy.first + b;
      const real wxy = value * wx.w[a] * wy.w[b] * inv_height(j);
      for (int n = 0; n < wz.count; ++n)
        access(i, j, wrap_index(wz.first + n, g.nz)) += wxy * wz.w[n];
    }
  }
}

// The same for two fields at once with the same weights (the second only when `both`).
template <class Access, class Second>
KOKKOS_INLINE_FUNCTION void spread(Access& access, real value, Second& second, real second_value,
                                   bool both, const AxisWeights& wx, const AxisWeights& wy,
                                   const AxisWeights& wz, const View1D<real>& inv_height,
                                   const fluid::GridViews& g) {
  for (int a = 0; a < wx.count; ++a) {
    const int i = wrap_index(wx.first + a, g.nx);
    for (int b = 0; b < wy.count; ++b) {
      const int j = wy.first + b;
      const real wxy = wx.w[a] * wy.w[b] * inv_height(j);
      for (int n = 0; n < wz.count; ++n) {
        const int k = wrap_index(wz.first + n, g.nz);
        access(i, j, k) += value * wxy * wz.w[n];
        if (both) second(i, j, k) += second_value * wxy * wz.w[n];
      }
    }
  }
}

// Adds the solid volume fraction of every grain to `solid` (cell centres, interior cells),
// through `kept`'s scatter.
inline void add_solid_fraction(const dem::GrainViews& grains, const FilterGrid& fg,
                               const View3D<real>& solid, KeptScatter& kept) {
  const auto x = grains.x;
  const auto radius = grains.radius;
  const fluid::GridViews g = fg.g;
  const real half_width = fg.half_width;
  const auto scatter = kept.onto(solid);
  Kokkos::parallel_for(
      "coupling::solid_fraction", RangePolicy(0, grains.count), KOKKOS_LAMBDA(const int p) {
        const Vec3 xp = load3(x, p);
        const real r = radius(p), h = half_width * 2 * r;
        const AxisWeights wx = uniform_axis_weights(xp.x, h, g.dx, 0);
        const AxisWeights wy = mirrored_axis_weights(xp.y, h, g.y_face, g.ny, g.ly);
        const AxisWeights wz = uniform_axis_weights(xp.z, h, g.dz, 0);
        auto access = scatter.access();
        spread(access, grain_volume(r) * g.inv_dx * g.inv_dz, wx, wy, wz, g.inv_dy_cell, g);
      });
  contribute_to(solid, scatter);
}

// The same through a scatter of its own (a one-off: outside the time loop, or a test).
inline void add_solid_fraction(const dem::GrainViews& grains, const FilterGrid& fg,
                               const View3D<real>& solid) {
  KeptScatter once;
  add_solid_fraction(grains, fg, solid, once);
}

// Adds scale * force(p) of every grain to the face fields as a force per unit volume (scale =
// -1 / (rho_f n) turns n substeps' summed grain forces into the fluid's momentum source per unit
// mass). With a coefficient view (not empty), also scale_c * coefficient(p) per unit volume to
// the cell centres of `coefficient_field` (the implicit drag's coefficient); with a solid field
// (not empty), the grains' solid volume fraction as add_solid_fraction adds it. One pass, through
// the caller's kept scatters.
template <class Source>
void add_face_forces(const dem::GrainViews& grains, const dem::Vec3View& force, real scale,
                     const FilterGrid& fg, const Source& source, ProjectionScatters& scatters,
                     const dem::RealView& coefficient = {}, real scale_c = 0,
                     const View3D<real>& coefficient_field = {}, const View3D<real>& solid = {}) {
  const auto x = grains.x;
  const auto radius = grains.radius;
  const fluid::GridViews g = fg.g;
  const auto v_edges = fg.v_edges;
  const real half_width = fg.half_width;
  const bool with_coefficient = coefficient.extent(0) > 0, with_solid = solid.extent(0) > 0;
  const auto su = scatters.u.onto(source.u);
  const auto sv = scatters.v.onto(source.v);
  const auto sw = scatters.w.onto(source.w);
  // Without a coefficient or a solid field their scatters target the unused cell.
  const auto sc = with_coefficient ? scatters.coefficient.onto(coefficient_field)
                                   : scatters.unused_coefficient.onto(scatters.unused);
  const auto ss =
      with_solid ? scatters.solid.onto(solid) : scatters.unused_solid.onto(scatters.unused);
  Kokkos::parallel_for(
      "coupling::face_forces", RangePolicy(0, grains.count), KOKKOS_LAMBDA(const int p) {
        const Vec3 xp = load3(x, p);
        const real volume_scale = g.inv_dx * g.inv_dz;
        const Vec3 f = load3(force, p) * (scale * volume_scale);
        const real c = with_coefficient ? coefficient(p) * scale_c * volume_scale : real(0);
        const real h = half_width * 2 * radius(p);
        const AxisWeights x_cells = uniform_axis_weights(xp.x, h, g.dx, 0);
        const AxisWeights x_faces = uniform_axis_weights(xp.x, h, g.dx, real(0.5) * g.dx);
        const AxisWeights y_cells = mirrored_axis_weights(xp.y, h, g.y_face, g.ny, g.ly);
        const AxisWeights y_faces = mirrored_axis_weights(xp.y, h, v_edges, g.ny - 1, g.ly);
        const AxisWeights z_cells = uniform_axis_weights(xp.z, h, g.dz, 0);
        const AxisWeights z_faces = uniform_axis_weights(xp.z, h, g.dz, real(0.5) * g.dz);
        auto au = su.access();
        auto av = sv.access();
        auto aw = sw.access();
        spread(au, f.x, x_faces, y_cells, z_cells, g.inv_dy_cell, g);
        spread(av, f.y, x_cells, y_faces, z_cells, g.inv_dy_face, g);
        spread(aw, f.z, x_cells, y_cells, z_faces, g.inv_dy_cell, g);
        // The coefficient and the solid fraction share the cell weights.
        auto ac = sc.access();
        auto as = ss.access();
        const real fraction = with_solid ? grain_volume(radius(p)) * volume_scale : real(0);
        if (with_coefficient)
          spread(ac, c, as, fraction, with_solid, x_cells, y_cells, z_cells, g.inv_dy_cell, g);
        else if (with_solid)
          spread(as, fraction, x_cells, y_cells, z_cells, g.inv_dy_cell, g);
      });
  contribute_to(source.u, su);
  contribute_to(source.v, sv);
  contribute_to(source.w, sw);
  if (with_solid) contribute_to(solid, ss);
  if (with_coefficient) contribute_to(coefficient_field, sc);
}

// The integral over the solver's control volumes of face values given by u(i, j, k), v(i, j, k)
// and w(i, j, k) (Views, or functors that form the value in the kernel), per component.
template <class U, class V, class W>
Vec3 face_integral_of(const U& u, const V& v, const W& w, const fluid::GridViews& g) {
  const auto dy_cell = g.dy_cell, dy_face = g.dy_face;
  const real area = g.dx * g.dz;
  const int ny = g.ny;
  real sum[3] = {0, 0, 0};
  Kokkos::parallel_reduce(
      "coupling::face_integral_u", fluid::interior_cells(g),
      KOKKOS_LAMBDA(const int i, const int j, const int k, real& s) {
        s += u(i, j, k) * dy_cell(j);
      },
      sum[0]);
  Kokkos::parallel_reduce(
      "coupling::face_integral_v", fluid::interior_cells(g),
      KOKKOS_LAMBDA(const int i, const int j, const int k, real& s) {
        if (j < ny) s += v(i, j, k) * dy_face(j);
      },
      sum[1]);
  Kokkos::parallel_reduce(
      "coupling::face_integral_w", fluid::interior_cells(g),
      KOKKOS_LAMBDA(const int i, const int j, const int k, real& s) {
        s += w(i, j, k) * dy_cell(j);
      },
      sum[2]);
  return Vec3(sum[0], sum[1], sum[2]) * area;
}

// The integral of a face field over the solver's control volumes, per component: for a momentum
// source per unit mass, the force it adds to the fluid divided by rho_f (m^4/s^2).
inline Vec3 face_integral(const fluid::Velocity& f, const fluid::GridViews& g) {
  return face_integral_of(f.u, f.v, f.w, g);
}

// The integral of B (u - u0) over the solver's face volumes, per component (m^4/s^2), B at the
// centres as fluid::apply_implicit_source reads it; the product is formed in the kernel.
inline Vec3 implicit_source_integral(const View3D<real>& centre_b, const fluid::Velocity& u,
                                     const fluid::Velocity& u0, const fluid::GridViews& g) {
  const fluid::FaceCoefficients b{centre_b};
  return face_integral_of(
      KOKKOS_LAMBDA(const int i, const int j, const int k) {
        return b.u(i, j, k) * (u.u(i, j, k) - u0.u(i, j, k));
      },
      KOKKOS_LAMBDA(const int i, const int j, const int k) {
        return b.v(i, j, k) * (u.v(i, j, k) - u0.v(i, j, k));
      },
      KOKKOS_LAMBDA(const int i, const int j, const int k) {
        return b.w(i, j, k) * (u.w(i, j, k) - u0.w(i, j, k));
      },
      g);
}

// Sum over the grains of a per-grain vector.
inline Vec3 grain_sum(const dem::Vec3View& f, int count) {
  real sum[3] = {0, 0, 0};
  for (int a = 0; a < 3; ++a)
    Kokkos::parallel_reduce(
        "coupling::grain_sum", RangePolicy(0, count),
        KOKKOS_LAMBDA(const int p, real& s) { s += f(p, a); }, sum[a]);
  return {sum[0], sum[1], sum[2]};
}

}  // namespace barchan::kernels::coupling
