// The grains of a scene: DemSettings and the initial grains from the [grains] and [domain]
// sections, and the grain state file (grains_final.csv) that a run writes and a later scene's
// grains.initial_state reads.
#pragma once

#include "core/dem/dem_engine.hpp"
#include "core/input/scene.hpp"

#include <string>

namespace barchan {

// DEM settings of the scene; the DEM step is the largest dt_fraction x t_R (smallest grain the
// scene can hold) that divides run.dt into a whole number of steps.
DemSettings dem_settings_from_scene(const Scene& scene, const HostGrains& grains);
int dem_substeps(const Scene& scene, const HostGrains& grains);

// grains.initial_state (if any) plus the grains of each [[insert]] table. Throws InputError.
HostGrains initial_grains_from_scene(const Scene& scene);

// CSV with a header: id,tag,x,y,z,vx,vy,vz,wx,wy,wz,radius,fixed (SI units; fixed 0 or 1).
void write_grain_state(const std::string& path, const HostGrains& grains);
HostGrains read_grain_state(const std::string& path);  // InputError naming file:line

}  // namespace barchan
