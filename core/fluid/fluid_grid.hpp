// FluidGrid: the staggered grid of the channel, uniform in x and z and stretched in y towards the
// no-slip walls by a hyperbolic tangent, with the host copies of its y coordinates (for output and
// interpolation) and the device metrics the kernels take (kernels/fluid/grid.hpp).
#pragma once

#include "kernels/fluid/grid.hpp"

#include <vector>

namespace barchan {

struct FluidGridSpec {
  int nx = 32, ny = 32, nz = 32;
  double lx = 0.4, ly = 0.025, lz = 0.1;
  // tanh stretching parameter gamma (0: uniform). One no-slip wall: y_f = L (1 - tanh(g (1 - s)) /
  // tanh g); two: y_f = L/2 (1 + tanh(g (2 s - 1)) / tanh g), s = j / ny.
  double stretching = 0;
  kernels::fluid::WallType bottom = kernels::fluid::WallType::no_slip;
  kernels::fluid::WallType top = kernels::fluid::WallType::free_slip;
  double top_velocity = 0;
};

// The face heights y_f(0..ny) of a spec (throws std::invalid_argument for stretching without a
// no-slip wall to stretch towards).
std::vector<double> stretched_y_faces(const FluidGridSpec& spec);

class FluidGrid {
 public:
  explicit FluidGrid(const FluidGridSpec& spec);

  const FluidGridSpec& spec() const { return spec_; }
  const kernels::fluid::GridViews& views() const { return views_; }
  long long cells() const { return views_.cells(); }
  // Host copies, same indexing as the device views (0..ny+1 for centres, 0..ny for faces).
  const std::vector<double>& y_face() const { return y_face_; }
  const std::vector<double>& y_centre() const { return y_centre_; }
  const std::vector<double>& dy_cell() const { return dy_cell_; }

 private:
  FluidGridSpec spec_;
  kernels::fluid::GridViews views_;
  std::vector<double> y_face_, y_centre_, dy_cell_;
};

}  // namespace barchan
