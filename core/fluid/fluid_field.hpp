// The stored fluid field (fluid_final.field): what a precursor run leaves for the runs that start
// from it (fluid.initial_field). A small binary file: the magic line "BARCHAN-FLUID-1\n", the grid
// (nx, ny, nz as int64; lx, ly, lz, the simulated time and the ny + 1 face heights as float64),
// then u (nx ny nz), v (nx (ny+1) nz, walls included) and w (nx ny nz) in (i, j, k) order, k
// fastest, native byte order (little-endian on every machine we build for).
#pragma once

#include "core/fluid/fluid_solver.hpp"

#include <string>

namespace barchan {

// Writes the whole velocity `velocity` (solver.host_velocity(), which every rank gathers)
// atomically (output_files.hpp). Throws RunError when it cannot.
void write_fluid_field(const std::string& path, const FluidSolver& solver,
                       const kernels::fluid::HostVelocity& velocity);
inline void write_fluid_field(const std::string& path, const FluidSolver& solver) {
  write_fluid_field(path, solver, solver.host_velocity());
}

// Sets the solver's velocity from a stored field: copied when the grids are the same, otherwise
// interpolated (linear in each direction, periodic in x and z; in y constant beyond the outermost
// stored points) and projected onto the new grid's divergence-free fields. The box must be the
// same. Throws InputError naming the file when it is unreadable, truncated or for another box.
void load_fluid_field(const std::string& path, FluidSolver& solver);

}  // namespace barchan
