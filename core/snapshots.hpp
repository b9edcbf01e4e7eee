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
// are written. On MPI the DEM is replicated: rank 0 writes, and a failure there is a RunError on
// every rank.
#pragma once

#include "core/phase_timer.hpp"
#include "core/scene.hpp"

#include <string>
#include <vector>

namespace barchan {

class Simulation;
class CheckpointWriter;
class CheckpointReader;

class Snapshots {
 public:
  // Off when output.snapshot_every is 0. Throws InputError when snapshots are asked of a build
  // without HDF5.
  Snapshots(const Scene& scene, std::string dir);

  // Writes a snapshot when the simulation has reached the next multiple of snapshot_every (the
  // first at t = 0): at the first step at or past each multiple, one when a step passes several.
  void after_step(const Simulation& simulation, PhaseTimer& timer);
  // The final state, unless the last snapshot already is of it.
  void at_end(const Simulation& simulation, PhaseTimer& timer);

  int written() const { return written_; }

  // The cadence and the series so far, for a checkpoint. Restored into the checkpoint's own
  // directory, the series continues (later files, if any, are written again under their numbers);
  // into another directory, numbering and cadence continue and the .xmf files list only the
  // snapshots written there.
  void save(CheckpointWriter& out) const;
  void restore(CheckpointReader& in, bool same_directory);

 private:
  void write(const Simulation& simulation, PhaseTimer& timer);
  void write_on_root(const Simulation& simulation);

  struct Entry {  // no padding: saved whole in checkpoints
    long long index;
    double time;
    long long grains;  // grains in that snapshot (-1: no grains file)
  };

  std::string directory_;     // DIR/snapshots
  double every_ = 0;          // s (0: off)
  long long next_mark_ = 0;   // the next multiple of every_ that is due
  long long last_step_ = -1;  // the step of the last snapshot
  int written_ = 0;
  std::vector<Entry> series_;     // on rank 0
  std::vector<int> fluid_shape_;  // nx, ny, nz of the fluid files (empty: no fluid)
};

}  // namespace barchan
