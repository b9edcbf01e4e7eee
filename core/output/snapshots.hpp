// Snapshots: HDF5 files of the grains and of the fluid at a cadence of simulated time
// (output.snapshot_every), each series with an XDMF file that ParaView opens as points and as a
// structured grid. Written into DIR/snapshots/:
//   grains_NNNNNN.h5  position, velocity, angular_velocity, force (N x 3), radius, id, tag, fixed
//                     and vertices (N), one row per grain;
//   fluid_NNNNNN.h5   x_nodes, y_nodes, z_nodes (the cell faces, y stretched) and, per cell,
//                     u, v, w (averaged from the faces to the centres), p, fluid_fraction and
//                     nu_sgs, as arrays [k][j][i] (z slowest, x fastest: XDMF's order);
//   grains.xmf, fluid.xmf  temporal collections of every snapshot so far, rewritten after each.
// Every dataset carries "unit" and "description" attributes, every file its time, step and
// snapshot number. NNNNNN counts the snapshots from 0 (t = 0); the last is the final state.
// Each file is written atomically (a temporary name, then a rename). Only the modules a scene has
// are written. On MPI every rank writes its own grains (rows in rank order) and its own block of
// the fluid into the same file (core/io/hdf5_file.hpp: parallel HDF5, or through rank 0 where the
// build's HDF5 is serial); rank 0 writes the .xmf files; a failure anywhere is a RunError on every
// rank.
#pragma once

#include "core/fluid/fluid_solver.hpp"
#include "core/output/output.hpp"
#include "kernels/dem/grains.hpp"

#include <optional>
#include <string>
#include <vector>

namespace barchan {

class SnapshotsOutput final : public Output {
 public:
  // Off when `every` is 0. Throws InputError when snapshots are asked of a build without HDF5
  // (`origin`: the scene key that asks, for the message).
  SnapshotsOutput(double every, const std::string& origin);

  const char* phase() const override { return "snapshots"; }
  // Into the checkpoint's own directory the series continues (the files a run wrote after the
  // checkpoint are removed, to be written again); into another directory, numbering and cadence
  // continue and the .xmf files list only the snapshots written there.
  void start(const Simulation& simulation, const OutputStart& start) override;
  // At the first step at or past each multiple of every (the first at t = 0).
  bool due(const Simulation&, const RunMoment& now) const override { return cadence_.due(now); }
  void write(const Simulation& simulation, const RunMoment& now) override;
  // The final state, unless the last snapshot already is of it.
  bool due_at_end(bool written_now) const override { return cadence_.enabled() && !written_now; }
  void close(const Simulation&) override;
  void serialize(Archive& a) override;

 private:
  // On rank 0: the new snapshot into the series and its .xmf files.
  void write_series(int index, double time, long long grains);

  struct Entry {  // no padding: saved whole in checkpoints
    long long index;
    double time;
    long long grains;  // grains in that snapshot (-1: no grains file)
  };

  Cadence cadence_;
  std::string directory_;  // DIR/snapshots
  RunLog* log_ = nullptr;
  int written_ = 0;
  std::vector<Entry> series_;     // on rank 0
  std::vector<int> fluid_shape_;  // nx, ny, nz of the fluid files (empty: no fluid)
};

}  // namespace barchan
