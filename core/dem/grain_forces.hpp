// The forces of a DEM step. The body forces (weight, and the still water's buoyancy and drag) are
// set by the integration kernel right after each drift (GrainIntegrator); then an ordered list of
// force contributions adds to them, each the interface GrainForceContribution and reading what
// DemForceState gives: the DEM's own "contacts" (grain-grain and grain-wall in one kernel), then
// those appended from outside (the coupling's fluid forces, which need every other force first,
// and which the integration kernel applies itself when it finishes a step: fused_integrator).
#pragma once

#include "kernels/dem/body_forces.hpp"
#include "kernels/dem/contact_forces.hpp"
#include "kernels/dem/integrate.hpp"

#include <memory>
#include <utility>
#include <vector>

namespace barchan {

// What a contribution reads of the DEM in one force evaluation (all of it the engine's).
struct DemForceState {
  const kernels::dem::GrainViews& grains;
  const kernels::dem::Box& box;
  const kernels::dem::WallSet& walls;
  const kernels::dem::NeighbourList& list;
  // Springs of the listed pairs, in the precision the scene asks for (the other has no rows).
  const kernels::dem::ContactHistory<double>& history;
  const kernels::dem::ContactHistory<float>& float_history;
  const kernels::dem::WallHistory& wall_history;  // springs of the grain-wall contacts
  real dt;  // the step; 0 for the forces at t = 0 (the springs do not advance)
  kernels::dem::ContactGuard guard;   // where contacts report overlaps (status.hpp)
  kernels::dem::SleepContacts sleep;  // the sleeping grains, when the engine has them
  // True for the contribution whose force the integration kernel applies (fused_integrator):
  // its add_forces keeps its books and launches nothing.
  bool applied_by_integration = false;
};

class GrainIntegrator;

// Why the DEM's per-grain rows change (GrainForceContribution's layout hooks).
enum class LayoutChange {
  reorder,    // the same grains in a new order (a spatial sort)
  removal,    // grains leave the run (an open outlet); the others may move up
  migration,  // decomposed: grains move between ranks (every rank at once), and may be sorted
  loaded,     // the rows were replaced by a checkpoint's; each contribution restores its own after
};

// Per-grain state of a contribution, kept in rows parallel to the DEM's owned rows (one per owned
// grain, in the same order): the DEM moves these rows with its own at every reorder, removal and
// migration between ranks (on the device where its own rows move there).
struct GrainColumns {
  std::vector<kernels::dem::RealView*> scalars;
  std::vector<kernels::dem::Vec3View*> vectors;
};

// One contribution to the grains' forces and torques, called once per force evaluation (host
// side: one virtual call per substep; its kernels are templates chosen when it was made). It may
// launch kernels but must not wait for them or read their results on the host.
class GrainForceContribution {
 public:
  virtual ~GrainForceContribution() = default;
  virtual const char* name() const = 0;
  // Adds its forces and torques to dem.grains.force and .torque.
  virtual void add_forces(const DemForceState& dem) = 0;
  // A speed this contribution does not drive grains beyond (the fluid's largest at the grains; 0
  // for none): with the grains' own speed it bounds how far they move within a batch.
  virtual double speed_limit() const { return 0; }
  // Around every change of the per-grain rows (LayoutChange says why): before, with the old rows;
  // after, with the new ones (and the grain_columns() moved, except after `loaded`). Decomposed,
  // every rank is told at the same moment.
  virtual void before_layout_change(const kernels::dem::GrainViews&, LayoutChange) {}
  virtual void after_layout_change(const kernels::dem::GrainViews&, LayoutChange) {}
  // The per-grain state the DEM moves with its rows (none by default).
  virtual GrainColumns grain_columns() { return {}; }
  // A contribution whose force on a grain needs every other force on it first, and nothing of
  // other grains, may instead be applied by the DEM's integration kernel as the first thing of
  // each step's finish, saving a launch per substep (the coupling's fluid forces do). It returns
  // that integrator (make_integrator_with_finish_force, for the weight and the DEM's sleeping
  // rule); nullptr: never fused. The DEM fuses at most one contribution, applies it after all the
  // others, and still calls its add_forces every substep (DemForceState::applied_by_integration).
  virtual std::unique_ptr<GrainIntegrator> fused_integrator(const kernels::Vec3& gravity,
                                                            bool sleep) const;
};

// The water at rest around settling grains (one-way, no fluid solver): off, or its drag law.
enum class StillWaterDrag { none, di_felice, schiller_naumann };

// The integration kernel (kernels/dem/integrate.hpp) with the body forces it sets after each drift,
// its template instance picked once.
class GrainIntegrator {
 public:
  virtual ~GrainIntegrator() = default;
  virtual void integrate(const kernels::dem::GrainViews& grains, const kernels::dem::Box& box,
                         real dt, kernels::dem::IntegrationPart part,
                         const kernels::dem::IntegrationChecks& checks,
                         const kernels::dem::SleepIntegration& sleep) const = 0;
  // force = body force, torque = 0 (the start of the force evaluation at t = 0).
  virtual void set_body_forces(const kernels::dem::GrainViews& grains) const = 0;
};

// Weight m g, and with `drag` not none the still water's buoyancy -rho_f V g and drag at slip -v;
// with `sleep`, the sleeping grains' rule in the kernel (else it is compiled out).
std::unique_ptr<GrainIntegrator> make_integrator(const kernels::Vec3& gravity, StillWaterDrag drag,
                                                 const kernels::dem::StillWater& water, bool sleep);

// What a plain integrator applies at a step's finish: nothing.
struct NoFinishForceSource {
  kernels::dem::NoFinishForce operator()() const { return {}; }
};

// The integration kernel's instance for a Body, the sleeping rule and a FinishForce
// (integrate.hpp), which `finish_source()` gives afresh at every call: its Views may have been
// reallocated since the last one.
template <bool Sleep, class Body, class FinishSource = NoFinishForceSource>
class Integrator final : public GrainIntegrator {
 public:
  explicit Integrator(const Body& body, FinishSource finish_source = {})
      : body_(body), finish_source_(std::move(finish_source)) {}
  void integrate(const kernels::dem::GrainViews& grains, const kernels::dem::Box& box, real dt,
                 kernels::dem::IntegrationPart part, const kernels::dem::IntegrationChecks& checks,
                 const kernels::dem::SleepIntegration& sleep) const override {
    kernels::dem::integrate<Sleep>(grains, box, dt, part, body_, checks, sleep, finish_source_());
  }
  void set_body_forces(const kernels::dem::GrainViews& grains) const override {
    kernels::dem::set_body_forces(grains, body_);
  }

 private:
  Body body_;
  FinishSource finish_source_;
};

// The weight m g (a scene with a fluid has no still water) and, at each step's finish, the
// FinishForce that finish_source() returns: a fused contribution's integrator.
template <class FinishSource>
std::unique_ptr<GrainIntegrator> make_integrator_with_finish_force(const kernels::Vec3& gravity,
                                                                   bool sleep,
                                                                   FinishSource finish_source) {
  using kernels::dem::Weight;
  if (sleep)
    return std::make_unique<Integrator<true, Weight, FinishSource>>(Weight{gravity},
                                                                    std::move(finish_source));
  return std::make_unique<Integrator<false, Weight, FinishSource>>(Weight{gravity},
                                                                   std::move(finish_source));
}

// "contacts": Hertz-Mindlin with `rolling` over the Verlet list (full or half) and against
// DemForceState::walls, in one kernel; with `any_open`, grains past an open axis touch nothing;
// with `float_history` the pairs' springs are DemForceState::float_history; with `sleep`, the
// sleeping grains' rule (contact_forces.hpp; else it is compiled out).
std::unique_ptr<GrainForceContribution> make_contacts(kernels::dem::RollingResistance rolling,
                                                      bool full_list, bool any_open,
                                                      bool float_history, bool sleep,
                                                      const kernels::dem::ContactModel& model);

}  // namespace barchan
