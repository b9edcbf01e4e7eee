// The force contributions of a DEM step: the interface each implements (GrainForceContribution),
// what they read of the DEM (DemForceState), and the DEM's own four: gravity, still water, grain
// contacts and wall contacts. DemEngine::compute_forces runs its list in order; the coupling's
// fluid forces are one more contribution, which whoever builds the pipeline appends.
#pragma once

#include "kernels/dem/contact_forces.hpp"
#include "kernels/dem/still_water.hpp"

#include <memory>

namespace barchan {

// What a contribution reads of the DEM in one force evaluation (all of it the engine's).
struct DemForceState {
  const kernels::dem::GrainViews& grains;
  const kernels::dem::Box& box;
  const kernels::dem::WallSet& walls;
  const kernels::dem::NeighbourList& list;
  const kernels::dem::ContactHistory& history;    // springs of the listed pairs
  const kernels::dem::WallHistory& wall_history;  // springs of the grain-wall contacts
  real dt;  // the step; 0 for the forces at t = 0 (the springs do not advance)
};

// One contribution to the grains' forces and torques, called once per force evaluation (host
// side: one virtual call per step; its kernels are templates chosen when it was made).
class GrainForceContribution {
 public:
  virtual ~GrainForceContribution() = default;
  virtual const char* name() const = 0;
  // Adds its forces and torques to dem.grains.force and .torque. Returns the largest overlap it
  // found (contacts; the others none) for the overlap guard.
  virtual kernels::dem::OverlapReport add_forces(const DemForceState& dem) = 0;
  // Around every reorder or removal of grains (per-grain rows move): before, with the old rows;
  // after, with the new ones.
  virtual void before_layout_change(const kernels::dem::GrainViews&) {}
  virtual void after_layout_change(const kernels::dem::GrainViews&) {}
};

// The water at rest around settling grains (one-way, no fluid solver): off, or its drag law.
enum class StillWaterDrag { none, di_felice, schiller_naumann };

// The DEM's own contributions, in the order the step adds them.
// "gravity": F = m g and T = 0. It starts the sum, so it comes first.
std::unique_ptr<GrainForceContribution> make_gravity(const kernels::Vec3& gravity);
// "still_water": buoyancy -rho_f V g and the drag of `drag` (not none) at slip velocity -v.
std::unique_ptr<GrainForceContribution> make_still_water(StillWaterDrag drag,
                                                         const kernels::dem::StillWater& water,
                                                         const kernels::Vec3& gravity);
// "grain_contacts": Hertz-Mindlin with `rolling` over the Verlet list (a full or a half list).
std::unique_ptr<GrainForceContribution> make_grain_contacts(
    kernels::dem::RollingResistance rolling, bool full_list,
    const kernels::dem::ContactModel& model);
// "wall_contacts": Hertz-Mindlin with `rolling` against DemForceState::walls.
std::unique_ptr<GrainForceContribution> make_wall_contacts(kernels::dem::RollingResistance rolling,
                                                           const kernels::dem::ContactModel& model);

}  // namespace barchan
