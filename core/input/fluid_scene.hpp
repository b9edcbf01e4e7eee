// The fluid of a scene: FluidSettings from the [fluid] and [domain] sections, and the solver built
// from them with its initial field (a stored field, or the laminar start with perturbations).
#pragma once

#include "core/fluid/fluid_solver.hpp"
#include "core/input/scene.hpp"

#include <memory>

namespace barchan {

FluidSettings fluid_settings_from_scene(const Scene& scene);

// The solver with its initial field set. Throws InputError (a bad stored field names its file).
std::unique_ptr<FluidSolver> fluid_solver_from_scene(const Scene& scene);

}  // namespace barchan
