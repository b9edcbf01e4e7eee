// GrainSet: the grains of a run (positions, velocities, spins, forces, radii, masses, ids, origin
// tags, fixed flags) as device Views, built from host arrays and copied back for output and tests.
#pragma once

#include "core/dem/contact_model.hpp"
#include "kernels/dem/grains.hpp"

#include <array>
#include <cstdint>
#include <vector>

namespace barchan {

// Grains on the host: what a scene's insertion or a file provides, and what tests inspect.
struct HostGrains {
  std::vector<std::array<double, 3>> x, v, omega, force, torque;
  std::vector<double> radius;
  std::vector<std::int64_t> id;
  std::vector<int> tag;
  std::vector<std::uint8_t> fixed;  // 1: the grain never moves (its inverse mass and inertia are 0)
  std::int64_t next_id = 0;         // one above every id used so far

  std::size_t size() const { return radius.size(); }
  // Appends a grain; its id is the next free one.
  void add(const std::array<double, 3>& position, double r,
           const std::array<double, 3>& velocity = {}, const std::array<double, 3>& spin = {},
           int origin_tag = 0, bool is_fixed = false);
};

// Device Views of the grains, masses and inertias from one density; a fixed grain keeps its mass
// (contacts use it) but gets zero inverse mass and inertia, so the integrator never moves it.
kernels::dem::GrainViews make_grain_views(const HostGrains& host, double density);
HostGrains copy_to_host(const kernels::dem::GrainViews& grains);
// Every grain field copied into host mirrors (the Views themselves where memory is the host's).
kernels::dem::HostGrainViews host_mirror(const kernels::dem::GrainViews& grains);

}  // namespace barchan
