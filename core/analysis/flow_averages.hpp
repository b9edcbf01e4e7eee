// FlowAverages: the water's local statistics over a time window (docs/analyses.md, "Local flow
// statistics"): per cell the time average of the cell-centred velocity and of its second moments,
// accumulated on the device (kernels/fluid/diagnostics.hpp), and at the window's end cut out in a
// sub-box around each dune: from one dune length upstream of its centroid to two downstream, a
// dune width either side of it, the whole depth (wrapped across the periodic x and z, and the whole
// axis where the box is longer than the domain).
#pragma once

#include "core/analysis/dune_morphology.hpp"
#include "core/fluid/fluid_solver.hpp"
#include "kernels/fluid/diagnostics.hpp"

#include <string>
#include <vector>

namespace barchan {

class Archive;

// One dune's sub-box: cell-centre coordinates (x and z unwrapped, increasing), and per cell
// [k][j][i] (x fastest) the means U, V, W and the covariances u'u', v'v', w'w', u'v'.
struct DuneFlow {
  std::string name;
  std::vector<double> x_nodes, y_nodes, z_nodes;  // the cells' faces [m]
  int nx = 0, ny = 0, nz = 0;
  std::vector<double> U, V, W, uu, vv, ww, uv;
};

class FlowAverages {
 public:
  explicit FlowAverages(const FluidGrid& grid);

  void reset();  // a window opens
  // One kernel launch, nothing read back; on x slabs the whole velocity is gathered first on
  // every rank (collective), so every rank holds the same sums.
  void sample(const FluidSolver& solver);
  long long samples() const { return samples_; }
  // The sub-boxes of the dunes present in `dunes` (the tracker's last measures).
  std::vector<DuneFlow> finish(const std::vector<DuneMeasure>& dunes) const;

  void serialize(Archive& a);

 private:
  const FluidGrid& grid_;
  kernels::fluid::CellMomentView sums_;
  kernels::fluid::Velocity whole_;  // the gathered velocity (x slabs only)
  long long samples_ = 0;
};

}  // namespace barchan
