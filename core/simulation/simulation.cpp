// Simulation construction and stepping (see simulation.hpp).
#include "core/simulation/simulation.hpp"

#include "base/errors.hpp"
#include "core/analysis/pile_shape.hpp"
#include "core/io/archive.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace barchan {

Simulation::Simulation(SimulationSetup setup)
    : timing_(setup.timing),
      dem_(std::move(setup.dem)),
      dem_substeps_(setup.dem_substeps),
      fluid_(std::move(setup.fluid)) {
  if (setup.coupling) {
    if (!dem_ || !fluid_) throw std::logic_error("Simulation: a coupling needs grains and a fluid");
    coupling_ = std::make_unique<Coupling>(*setup.coupling, *fluid_, *dem_);
    dem_->add_force_contribution(*coupling_);  // the fluid forces, after the DEM's own
  }
}

double Simulation::next_dt() const {
  const double remaining = timing_.end_time - time_;
  if (!fluid_) return std::min(timing_.dt, remaining);
  // The fluid's adaptive step, capped by run.dt; with grains, a whole number of DEM steps.
  double dt = fluid_->stable_dt(std::min(timing_.dt, remaining));
  if (coupling_) dt = std::min(dt, coupling_->stable_dt());  // the lagged drag exchange
  if (dem_) {
    const double dem_dt = dem_->settings().dt;
    // The fluid step is at least one DEM step, which must not overrun the exchange's cap.
    if (coupling_ && coupling_->stable_dt() < dem_dt && dt < remaining)
      throw RunError(fmt::format(
          "coupling: before step {} (t = {:g} s) the explicit drag exchange allows a fluid step "
          "of {:.3g} s, less than one DEM step ({:.3g} s): lower grains.dt_fraction or set "
          "coupling.implicit_drag = true",
          steps_ + 1, time_, coupling_->stable_dt(), dem_dt));
    dt = dt >= remaining ? remaining : std::max(1.0, std::floor(dt / dem_dt)) * dem_dt;
  }
  return dt;
}

bool Simulation::finished() const {
  // Relative slack so that end_time = n * dt ends after exactly n steps despite rounding.
  return settled_ || time_ >= timing_.end_time * (1 - 1e-12) ||
         (timing_.max_steps > 0 && steps_ >= timing_.max_steps);
}

void Simulation::step(PhaseTimer& timer) {
  last_dt_ = next_dt();
  if (coupling_) {
    auto phase = timer.scope("coupling");
    coupling_->feed_fluid();
  }
  if (fluid_) {
    auto phase = timer.scope("fluid");
    fluid_->step(last_dt_);
    cell_steps_ += fluid_->grid().cells();
  }
  if (coupling_) {
    auto phase = timer.scope("coupling");
    coupling_->sample_fluid(last_dt_);
  }
  if (dem_) {
    auto phase = timer.scope("grains");
    // A step shorter than run.dt takes proportionally fewer DEM steps (at least one).
    const int substeps =
        last_dt_ == timing_.dt
            ? dem_substeps_
            : std::max(1, static_cast<int>(std::ceil(last_dt_ / dem_->settings().dt - 1e-9)));
    // One batch: the DEM's status is read once, at its end (grains leave only then).
    particle_steps_ += dem_->total_grains() * substeps;
    dem_->advance(substeps);
  }
  ++steps_;
  // Exact time from the step count while the step is run.dt, so no error accumulates; the sum of
  // the steps with the fluid's adaptive step.
  if (fluid_)
    time_ = last_dt_ >= timing_.end_time - time_ ? timing_.end_time : time_ + last_dt_;
  else
    time_ = last_dt_ == timing_.dt ? static_cast<double>(steps_) * timing_.dt : timing_.end_time;
  update_settled();
}

void Simulation::update_settled() {
  if (!dem_ || !(timing_.settled_speed > 0)) return;
  if (dem_->max_speed() >= timing_.settled_speed)
    slow_since_ = -1;
  else if (slow_since_ < 0)
    slow_since_ = time_;
  settled_ = slow_since_ >= 0 && time_ - slow_since_ >= timing_.settled_window * (1 - 1e-12);
}

nlohmann::ordered_json Simulation::results() const {
  nlohmann::ordered_json modules = nlohmann::ordered_json::array();
  nlohmann::ordered_json r = {{"sim_time", time_}};
  if (dem_) {
    modules.push_back("grains");
    r["grains"] = dem_->report();
    r["grains"]["settled_at_s"] = settled_ ? nlohmann::ordered_json(slow_since_) : nullptr;
    r["grains"]["piles"] = pile_shapes_report(dem_->host_grains());
  }
  if (fluid_) {
    modules.push_back("fluid");
    r["fluid"] = fluid_->report();
    r["fluid"]["last_dt_s"] = last_dt_;
  }
  if (coupling_) {
    modules.push_back("coupling");
    r["coupling"] = coupling_->report();
  }
  r["modules"] = modules;
  return r;
}

std::string Simulation::module_names() const {
  std::string names;
  for (const auto& [built, name] :
       {std::pair{dem_ != nullptr, "grains"}, std::pair{fluid_ != nullptr, "fluid"},
        std::pair{coupling_ != nullptr, "coupling"}})
    if (built) names += (names.empty() ? "" : ",") + std::string(name);
  return names;
}

void Simulation::serialize(Archive& a) {
  std::string modules = module_names();
  a.text("simulation.modules", modules);
  if (modules != module_names())
    throw InputError(fmt::format("checkpoint '{}' holds the modules '{}', this scene builds '{}'",
                                 a.path(), modules, module_names()));
  a.value("simulation.time", time_);
  a.value("simulation.steps", steps_);
  a.value("simulation.last_dt", last_dt_);
  a.value("simulation.cell_steps", cell_steps_);
  a.value("simulation.particle_steps", particle_steps_);
  a.value("simulation.slow_since", slow_since_);
  a.value("simulation.settled", settled_);
  if (dem_) dem_->serialize(a);
  if (fluid_) fluid_->serialize(a);
  if (coupling_) coupling_->serialize(a);
}

}  // namespace barchan
