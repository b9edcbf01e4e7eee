// The grain arrays as the DEM kernels see them: a plain struct of Views (one per field, struct of
// arrays) with its host-mirror twin and the one list of its fields, the periodic box, and the
// minimum-image convention. core/dem/grain_set.hpp owns them.
#pragma once

#include "base/types.hpp"
#include "base/vec3.hpp"

#include <cstdint>

namespace barchan::kernels::dem {

using Vec3View = Kokkos::View<real* [3], MemSpace>;
using RealView = Kokkos::View<real*, MemSpace>;
using IdView = Kokkos::View<std::int64_t*, MemSpace>;
using IntView = Kokkos::View<int*, MemSpace>;

// Where a set of grain arrays lives: the device Views themselves, or their host mirrors.
struct OnDevice {
  template <class DeviceView>
  using view = DeviceView;
};
struct OnHost {
  template <class DeviceView>
  using view = typename DeviceView::HostMirror;
};

// One array per grain field; each field is also listed in for_each_grain_field below.
template <class Where>
struct GrainArrays {
  template <class DeviceView>
  using ViewOf = typename Where::template view<DeviceView>;

  ViewOf<Vec3View> x, v, omega, force, torque;
  // inv_mass with the coupling's added mass; inv_mass and inv_inertia 0 for a fixed grain
  ViewOf<RealView> radius, mass, inv_mass, inv_inertia;
  ViewOf<IdView> id;    // global id, never reused
  ViewOf<IntView> tag;  // origin tag (which pile a grain came from)
  // Rows [0, count) are the grains this rank owns: every per-grain kernel runs over them. Under a
  // spatial decomposition (core/dem/grain_decomposition.hpp) rows [count, count + ghosts) hold
  // copies of other ranks' grains near this rank's sub-domain, which only the binning, the
  // neighbour list and the contacts read as partners.
  int count = 0;
  int ghosts = 0;
};
using GrainViews = GrainArrays<OnDevice>;    // what the kernels take
using HostGrainViews = GrainArrays<OnHost>;  // their host mirrors

// The grain fields, named once: each(name, g.field...) for every field of GrainArrays in this
// order, over one or several sets at once (device Views with their host mirrors, say). The DEM's
// reorder, its checkpoint records ("dem." + name), its memory count and the host copies iterate
// it, so a new field is its member above and its line here.
template <class Each, class... Grains>
void for_each_grain_field(Each&& each, Grains&... g) {
  each("x", g.x...);
  each("v", g.v...);
  each("omega", g.omega...);
  each("force", g.force...);
  each("torque", g.torque...);
  each("radius", g.radius...);
  each("mass", g.mass...);
  each("inv_mass", g.inv_mass...);
  each("inv_inertia", g.inv_inertia...);
  each("id", g.id...);
  each("tag", g.tag...);
}

// The box the grains live in; periodic axes wrap, the others are bounded by walls or open.
struct Box {
  real lo[3] = {0, 0, 0};
  real hi[3] = {1, 1, 1};
  bool periodic[3] = {false, false, false};

  KOKKOS_FORCEINLINE_FUNCTION real length(int axis) const { return hi[axis] - lo[axis]; }

  // The shortest separation vector between two points under the periodic axes.
  KOKKOS_FORCEINLINE_FUNCTION Vec3 minimum_image(Vec3 d) const {
    real c[3] = {d.x, d.y, d.z};
    for (int a = 0; a < 3; ++a) {
      if (!periodic[a]) continue;
      const real l = hi[a] - lo[a];
      if (c[a] > real(0.5) * l) c[a] -= l;
      if (c[a] < real(-0.5) * l) c[a] += l;
    }
    return {c[0], c[1], c[2]};
  }

  // Wraps a position into [lo, hi) along the periodic axes.
  KOKKOS_FORCEINLINE_FUNCTION Vec3 wrap(Vec3 p) const {
    real c[3] = {p.x, p.y, p.z};
    for (int a = 0; a < 3; ++a) {
      if (!periodic[a]) continue;
      const real l = hi[a] - lo[a];
      if (c[a] >= hi[a]) c[a] -= l;
      if (c[a] < lo[a]) c[a] += l;
    }
    return {c[0], c[1], c[2]};
  }
};

}  // namespace barchan::kernels::dem
