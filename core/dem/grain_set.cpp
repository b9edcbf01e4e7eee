// Host <-> device copies of the grains (see grain_set.hpp).
#include "core/dem/grain_set.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <type_traits>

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
  HostGrainViews h;
  g.count = h.count = n;
  for_each_grain_field(
      [&](const char* name, auto& view, auto& mirror) {
        view = std::decay_t<decltype(view)>(std::string("grains::") + name, n);
        mirror = Kokkos::create_mirror_view(view);
      },
      g, h);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      h.x(i, k) = host.x[i][k];
      h.v(i, k) = host.v[i][k];
      h.omega(i, k) = host.omega[i][k];
      h.force(i, k) = host.force[i][k];
      h.torque(i, k) = host.torque[i][k];
    }
    const double r = host.radius[i];
    const double m = density * 4.0 / 3.0 * M_PI * r * r * r;
    h.radius(i) = r;
    h.mass(i) = m;
    const bool is_fixed = host.fixed[i] != 0;
    h.inv_mass(i) = is_fixed ? 0 : 1 / m;
    h.inv_inertia(i) = is_fixed ? 0 : 1 / (0.4 * m * r * r);  // solid sphere I = 2/5 m r^2
    if (is_fixed)
      for (int k = 0; k < 3; ++k) h.v(i, k) = h.omega(i, k) = 0;
    h.id(i) = host.id[i];
    h.tag(i) = host.tag[i];
  }
  for_each_grain_field(
      [](const char*, auto& view, auto& mirror) { Kokkos::deep_copy(view, mirror); }, g, h);
  return g;
}

kernels::dem::HostGrainViews host_mirror(const kernels::dem::GrainViews& g) {
  kernels::dem::HostGrainViews d;
  d.count = g.count;
  for_each_grain_field(
      [](const char*, const auto& view, auto& mirror) {
        mirror = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), view);
      },
      g, d);
  return d;
}

HostGrains copy_to_host(const kernels::dem::GrainViews& g) {
  const kernels::dem::HostGrainViews d = host_mirror(g);  // the device's arrays on the host
  HostGrains h;
  for (int i = 0; i < g.count; ++i) {
    h.x.push_back({d.x(i, 0), d.x(i, 1), d.x(i, 2)});
    h.v.push_back({d.v(i, 0), d.v(i, 1), d.v(i, 2)});
    h.omega.push_back({d.omega(i, 0), d.omega(i, 1), d.omega(i, 2)});
    h.force.push_back({d.force(i, 0), d.force(i, 1), d.force(i, 2)});
    h.torque.push_back({d.torque(i, 0), d.torque(i, 1), d.torque(i, 2)});
    h.radius.push_back(d.radius(i));
    h.id.push_back(d.id(i));
    h.next_id = std::max(h.next_id, d.id(i) + 1);
    h.tag.push_back(d.tag(i));
    h.fixed.push_back(d.inv_mass(i) == 0 ? 1 : 0);
  }
  return h;
}

}  // namespace barchan
