// Simulation construction and stepping (see simulation.hpp).
#include "core/simulation.hpp"

#include "core/errors.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace barchan {

namespace {
// Modules whose physics later issues add; enabling one in this build is an input error.
constexpr const char* modules_not_yet_built[] = {"grains", "fluid", "coupling"};
}  // namespace

Simulation::Simulation(const Scene& scene)
    : end_time_(scene.real("run.end_time")),
      dt_(scene.real("run.dt")),
      max_steps_(scene.integer("run.max_steps")) {
  for (const char* module : modules_not_yet_built)
    if (scene.enabled(module))
      throw InputError(
          fmt::format("{}: [{}] is enabled but this build of barchan has no {} module yet; set "
                      "{}.enabled = false",
                      scene.origin(std::string(module) + ".enabled"), module, module, module));
  if (dt_ > end_time_)
    throw InputError(fmt::format("{}: run.dt ({:g} s) is larger than run.end_time ({:g} s)",
                                 scene.origin("run.dt"), dt_, end_time_));
}

bool Simulation::finished() const {
  // Relative slack so that end_time = n * dt ends after exactly n steps despite rounding.
  return time_ >= end_time_ * (1 - 1e-12) || (max_steps_ > 0 && steps_ >= max_steps_);
}

void Simulation::step(PhaseTimer& timer) {
  auto phase = timer.scope("step");
  last_dt_ = std::min(dt_, end_time_ - time_);
  ++steps_;
  // Exact time from the step count while the step is uniform, so no error accumulates.
  time_ = last_dt_ == dt_ ? static_cast<double>(steps_) * dt_ : end_time_;
}

std::vector<std::string> Simulation::timeseries_columns() const {
  return {"step", "time", "dt"};
}

std::vector<double> Simulation::timeseries_row() const {
  return {static_cast<double>(steps_), time_, last_dt_};
}

nlohmann::ordered_json Simulation::results() const {
  return {{"sim_time", time_}, {"modules", nlohmann::ordered_json::array()}};
}

}  // namespace barchan
