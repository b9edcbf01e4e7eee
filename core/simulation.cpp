// Simulation construction and stepping (see simulation.hpp).
#include "core/simulation.hpp"

#include "core/errors.hpp"
#include "core/fluid_field.hpp"
#include "core/fluid_scene.hpp"
#include "core/grain_scene.hpp"
#include "core/parallel.hpp"
#include "core/pile_shape.hpp"
#include "kernels/dem/integrate.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace barchan {

namespace {
// Modules whose physics later issues add; enabling one in this build is an input error.
constexpr const char* modules_not_yet_built[] = {"coupling"};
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
  if (scene.enabled("grains")) {
    const HostGrains grains = initial_grains_from_scene(scene);
    dem_substeps_ = dem_substeps(scene, grains);
    dem_ = std::make_unique<DemEngine>(dem_settings_from_scene(scene, grains), grains);
    settled_speed_ = scene.real("grains.settled_speed");
    settled_window_ = scene.real("grains.settled_window");
  }
  if (scene.enabled("fluid")) {
    // The fluid is not decomposed yet: more ranks would each compute the whole channel.
    if (parallel::size() > 1)
      throw InputError(fmt::format("{}: [fluid] runs on one MPI rank in this build (no domain "
                                   "decomposition yet); run it without mpiexec or with -n 1",
                                   scene.origin("fluid.enabled")));
    fluid_ = fluid_solver_from_scene(scene);
    statistics_ = std::make_unique<ChannelStatistics>(fluid_->grid());
    statistics_from_ = scene.real("fluid.statistics_from");
    statistics_every_ = scene.integer("fluid.statistics_every");
  }
}

double Simulation::next_dt() const {
  const double remaining = end_time_ - time_;
  if (!fluid_) return std::min(dt_, remaining);
  // The fluid's adaptive step, capped by run.dt; with grains, a whole number of DEM steps.
  double dt = fluid_->stable_dt(std::min(dt_, remaining));
  if (dem_) {
    const double dem_dt = dem_->settings().dt;
    dt = dt >= remaining ? remaining : std::max(1.0, std::floor(dt / dem_dt)) * dem_dt;
  }
  return dt;
}

bool Simulation::finished() const {
  // Relative slack so that end_time = n * dt ends after exactly n steps despite rounding.
  return settled_ || time_ >= end_time_ * (1 - 1e-12) || (max_steps_ > 0 && steps_ >= max_steps_);
}

void Simulation::step(PhaseTimer& timer) {
  last_dt_ = next_dt();
  if (fluid_) {
    {
      auto phase = timer.scope("fluid");
      fluid_->step(last_dt_);
    }
    cell_steps_ += fluid_->grid().cells();
    if (time_ + last_dt_ >= statistics_from_ && (steps_ + 1) % statistics_every_ == 0) {
      auto phase = timer.scope("statistics");
      statistics_->sample(*fluid_);
    }
  }
  if (dem_) {
    auto phase = timer.scope("grains");
    // A step shorter than run.dt takes proportionally fewer DEM steps (at least one).
    const int substeps =
        last_dt_ == dt_
            ? dem_substeps_
            : std::max(1, static_cast<int>(std::ceil(last_dt_ / dem_->settings().dt - 1e-9)));
    for (int k = 0; k < substeps; ++k) {
      particle_steps_ += dem_->grains().count;
      dem_->step();
    }
  }
  ++steps_;
  // Exact time from the step count while the step is run.dt, so no error accumulates; the sum of
  // the steps with the fluid's adaptive step.
  if (fluid_)
    time_ = last_dt_ >= end_time_ - time_ ? end_time_ : time_ + last_dt_;
  else
    time_ = last_dt_ == dt_ ? static_cast<double>(steps_) * dt_ : end_time_;
  if (dem_ && settled_speed_ > 0) {
    if (kernels::dem::max_speed(dem_->grains()) >= settled_speed_)
      slow_since_ = -1;
    else if (slow_since_ < 0)
      slow_since_ = time_;
    settled_ = slow_since_ >= 0 && time_ - slow_since_ >= settled_window_ * (1 - 1e-12);
  }
}

std::vector<std::string> Simulation::timeseries_columns() const {
  std::vector<std::string> columns{"step", "time", "dt"};
  if (dem_)
    for (const char* c : {"grains", "grains_removed", "grain_kinetic_energy", "max_grain_speed",
                          "max_overlap_ratio", "neighbour_rebuilds"})
      columns.emplace_back(c);
  if (fluid_)
    for (const char* c : {"fluid_cfl", "bulk_velocity", "mean_pressure_gradient", "friction_velocity",
                          "fluid_kinetic_energy", "divergence"})
      columns.emplace_back(c);
  return columns;
}

std::vector<double> Simulation::timeseries_row() const {
  std::vector<double> row{static_cast<double>(steps_), time_, last_dt_};
  if (dem_) {
    row.push_back(dem_->grains().count);
    row.push_back(static_cast<double>(dem_->removed_grains()));
    row.push_back(kernels::dem::kinetic_energy(dem_->grains()));
    row.push_back(kernels::dem::max_speed(dem_->grains()));
    row.push_back(dem_->max_overlap_ratio());
    row.push_back(static_cast<double>(dem_->rebuilds()));
  }
  if (fluid_) {
    row.push_back(fluid_->cfl(last_dt_));
    row.push_back(fluid_->bulk_velocity());
    row.push_back(fluid_->mean_pressure_gradient());
    row.push_back(fluid_->friction_velocity());
    row.push_back(fluid_->kinetic_energy());
    row.push_back(fluid_->last_divergence());
  }
  return row;
}

nlohmann::ordered_json Simulation::results() const {
  nlohmann::ordered_json modules = nlohmann::ordered_json::array();
  nlohmann::ordered_json r = {{"sim_time", time_}};
  if (dem_) {
    modules.push_back("grains");
    nlohmann::ordered_json phases = nlohmann::ordered_json::object();
    for (const auto& [name, t] : dem_->timer().phases()) phases[name] = t.seconds;
    r["grains"] = {{"count", dem_->grains().count},
                   {"removed", dem_->removed_grains()},
                   {"removed_mass_kg", dem_->removed_mass()},
                   {"dem_dt_s", dem_->settings().dt},
                   {"dem_steps", dem_->steps()},
                   {"kinetic_energy_j", kernels::dem::kinetic_energy(dem_->grains())},
                   {"neighbour_rebuilds", dem_->rebuilds()},
                   {"settled_at_s", settled_ ? nlohmann::ordered_json(slow_since_) : nullptr},
                   {"phase_seconds", phases},
                   {"piles", nlohmann::ordered_json::array()}};
    for (const PileShape& p : pile_shapes(dem_->host_grains()))
      r["grains"]["piles"].push_back({{"tag", p.tag},
                                      {"grains", p.grains},
                                      {"centroid_x_m", p.centroid_x},
                                      {"centroid_z_m", p.centroid_z},
                                      {"radius_m", p.radius},
                                      {"height_m", p.height}});
  }
  if (fluid_) {
    modules.push_back("fluid");
    const FluidSettings& fs = fluid_->settings();
    const double nu = fs.viscosity, ut = statistics_->friction_velocity(nu);
    const double ut_wall = statistics_->samples() > 0 ? ut : fluid_->friction_velocity();
    // The channel half height delta: the whole height under a free surface, half of it when closed.
    const double delta = fs.grid.top == kernels::fluid::WallType::no_slip ? 0.5 * fs.grid.ly : fs.grid.ly;
    r["fluid"] = {{"grid", {fs.grid.nx, fs.grid.ny, fs.grid.nz}},
                  {"top", fs.grid.top == kernels::fluid::WallType::no_slip ? "no_slip" : "free_slip"},
                  {"cells", fluid_->grid().cells()},
                  {"steps", fluid_->steps()},
                  {"last_dt_s", last_dt_},
                  {"first_cell_y_plus", fluid_->grid().y_face()[1] * ut_wall / nu},
                  {"bulk_velocity_m_s", fluid_->bulk_velocity()},
                  {"mean_pressure_gradient_pa_m", fluid_->mean_pressure_gradient()},
                  {"friction_velocity_now_m_s", fluid_->friction_velocity()},
                  {"statistics_samples", statistics_->samples()},
                  {"friction_velocity_mean_m_s", ut},
                  {"re_tau", ut * delta / nu},
                  {"re_bulk", fluid_->bulk_velocity() * 2 * delta / nu},
                  {"last_divergence", fluid_->last_divergence()},
                  {"poisson", fluid_->poisson_name()},
                  {"phase_seconds", nlohmann::ordered_json::object()}};
    for (const auto& [name, t] : fluid_->timer().phases()) r["fluid"]["phase_seconds"][name] = t.seconds;
  }
  r["modules"] = modules;
  return r;
}

void Simulation::write_final_state(const std::string& dir) const {
  if (dem_) write_grain_state(dir + "/grains_final.csv", dem_->host_grains());
  if (fluid_) {
    write_fluid_field(dir + "/fluid_final.field", *fluid_);
    if (statistics_->samples() > 0)
      statistics_->write_csv(dir + "/fluid_statistics.csv", fluid_->settings().viscosity);
  }
}

}  // namespace barchan
