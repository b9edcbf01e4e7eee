// Host <-> device copies of the grains (see grain_set.hpp).
#include "core/grain_set.hpp"

#include <algorithm>
#include <cmath>

namespace barchan {

void HostGrains::add(const std::array<double, 3>& position, double r,
                     const std::array<double, 3>& velocity, const std::array<double, 3>& spin,
                     int origin_tag, bool is_fixed) {
  x.push_back(position);
  v.push_back(velocity);
  omega.push_back(spin);
  force.push_back({0, 0, 0});
  torque.push_back({0, 0, 0});
  radius.push_back(r);
  id.push_back(next_id++);
  tag.push_back(origin_tag);
  fixed.push_back(is_fixed ? 1 : 0);
}

kernels::dem::GrainViews make_grain_views(const HostGrains& host, double density) {
  using namespace kernels::dem;
  const int n = static_cast<int>(host.size());
  GrainViews g;
  g.count = n;
  g.x = Vec3View("grains::x", n);
  g.v = Vec3View("grains::v", n);
  g.omega = Vec3View("grains::omega", n);
  g.force = Vec3View("grains::force", n);
  g.torque = Vec3View("grains::torque", n);
  g.radius = RealView("grains::radius", n);
  g.mass = RealView("grains::mass", n);
  g.inv_mass = RealView("grains::inv_mass", n);
  g.inv_inertia = RealView("grains::inv_inertia", n);
  g.id = IdView("grains::id", n);
  g.tag = IntView("grains::tag", n);
  auto x = Kokkos::create_mirror_view(g.x), v = Kokkos::create_mirror_view(g.v),
       omega = Kokkos::create_mirror_view(g.omega), force = Kokkos::create_mirror_view(g.force),
       torque = Kokkos::create_mirror_view(g.torque);
  auto radius = Kokkos::create_mirror_view(g.radius), mass = Kokkos::create_mirror_view(g.mass),
       inv_mass = Kokkos::create_mirror_view(g.inv_mass),
       inv_inertia = Kokkos::create_mirror_view(g.inv_inertia);
  auto id = Kokkos::create_mirror_view(g.id);
  auto tag = Kokkos::create_mirror_view(g.tag);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      x(i, k) = host.x[i][k];
      v(i, k) = host.v[i][k];
      omega(i, k) = host.omega[i][k];
      force(i, k) = host.force[i][k];
      torque(i, k) = host.torque[i][k];
    }
    const double r = host.radius[i];
    const double m = density * 4.0 / 3.0 * M_PI * r * r * r;
    radius(i) = r;
    mass(i) = m;
    const bool is_fixed = host.fixed[i] != 0;
    inv_mass(i) = is_fixed ? 0 : 1 / m;
    inv_inertia(i) = is_fixed ? 0 : 1 / (0.4 * m * r * r);  // solid sphere I = 2/5 m r^2
    if (is_fixed)
      for (int k = 0; k < 3; ++k) v(i, k) = omega(i, k) = 0;
    id(i) = host.id[i];
    tag(i) = host.tag[i];
  }
  Kokkos::deep_copy(g.x, x);
  Kokkos::deep_copy(g.v, v);
  Kokkos::deep_copy(g.omega, omega);
  Kokkos::deep_copy(g.force, force);
  Kokkos::deep_copy(g.torque, torque);
  Kokkos::deep_copy(g.radius, radius);
  Kokkos::deep_copy(g.mass, mass);
  Kokkos::deep_copy(g.inv_mass, inv_mass);
  Kokkos::deep_copy(g.inv_inertia, inv_inertia);
  Kokkos::deep_copy(g.id, id);
  Kokkos::deep_copy(g.tag, tag);
  return g;
}

HostGrains copy_to_host(const kernels::dem::GrainViews& g) {
  const auto x = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), g.x);
  const auto v = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), g.v);
  const auto omega = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), g.omega);
  const auto force = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), g.force);
  const auto torque = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), g.torque);
  const auto radius = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), g.radius);
  const auto id = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), g.id);
  const auto tag = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), g.tag);
  const auto inv_mass = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), g.inv_mass);
  HostGrains h;
  for (int i = 0; i < g.count; ++i) {
    h.x.push_back({x(i, 0), x(i, 1), x(i, 2)});
    h.v.push_back({v(i, 0), v(i, 1), v(i, 2)});
    h.omega.push_back({omega(i, 0), omega(i, 1), omega(i, 2)});
    h.force.push_back({force(i, 0), force(i, 1), force(i, 2)});
    h.torque.push_back({torque(i, 0), torque(i, 1), torque(i, 2)});
    h.radius.push_back(radius(i));
    h.id.push_back(id(i));
    h.next_id = std::max(h.next_id, id(i) + 1);
    h.tag.push_back(tag(i));
    h.fixed.push_back(inv_mass(i) == 0 ? 1 : 0);
  }
  return h;
}

}  // namespace barchan
