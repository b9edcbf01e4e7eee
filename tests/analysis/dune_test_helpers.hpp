// Grain sets for the dune tests (test_dune_morphology.cpp, test_grain_motion.cpp): blocks of
// touching grains on a lattice, whose dunes, sizes and centroids are known by construction, and the
// dune map that sees them.
#pragma once

#include "core/analysis/dune_morphology.hpp"

namespace barchan::dune_test {

constexpr double r = 1e-4;  // grain radius [m]
constexpr double d = 2 * r;

inline DuneMapSettings map_settings() {
  DuneMapSettings s;
  s.cell = 2 * d;
  s.min_height = 1.5 * d;
  s.min_grains = 20;
  s.box_lo = {0, 0, 0};
  s.box_hi = {0.04, 0.01, 0.02};
  s.periodic_z = true;
  s.density = 2500;
  return s;
}

// A block of nx x ny x nz touching grains with its lower corner at (x0, 0, z0), origin tag `tag`.
inline void add_block(HostGrains& g, double x0, double z0, int nx, int ny, int nz, int tag) {
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k)
        g.add({x0 + r + i * d, r + j * d, z0 + r + k * d}, r, {}, {}, tag);
}

}  // namespace barchan::dune_test
