// Simulation construction and stepping (see simulation.hpp).
#include "core/simulation.hpp"

#include "core/checkpoint.hpp"
#include "core/coupling.hpp"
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

// The dune map of a scene: cell and height in mean diameters of the free grains, the DEM's box.
DuneMapSettings dune_map_settings(const Scene& scene, const DemSettings& dem, const HostGrains& g) {
  double diameters = 0;
  long long free_grains = 0;
  for (std::size_t i = 0; i < g.size(); ++i)
    if (!g.fixed[i]) {
      diameters += 2 * g.radius[i];
      ++free_grains;
    }
  if (free_grains == 0)
    throw InputError(fmt::format("{}: [dunes] needs free grains, and the scene has none",
                                 scene.origin("dunes.enabled")));
  const double d = diameters / static_cast<double>(free_grains);
  DuneMapSettings s;
  s.cell = scene.real("dunes.cell") * d;
  s.min_height = scene.real("dunes.min_height") * d;
  s.min_grains = scene.integer("dunes.min_grains");
  s.floor = dem.box_lo[1];
  s.box_lo = dem.box_lo;
  s.box_hi = dem.box_hi;
  s.periodic_x = dem.boundary[0] == GrainBoundary::periodic;
  s.periodic_z = dem.boundary[2] == GrainBoundary::periodic;
  s.density = dem.material.density;
  return s;
}

}  // namespace

Simulation::Simulation(const Scene& scene)
    : end_time_(scene.real("run.end_time")),
      dt_(scene.real("run.dt")),
      max_steps_(scene.integer("run.max_steps")) {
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
  if (scene.enabled("coupling")) {
    if (!dem_ || !fluid_)
      throw InputError(fmt::format("{}: [coupling] needs both [grains] and [fluid] enabled",
                                   scene.origin("coupling.enabled")));
    coupling_ = std::make_unique<Coupling>(coupling_settings_from_scene(scene), *fluid_, *dem_);
    dem_->add_force_contribution(*coupling_);  // the fluid forces, after the DEM's own
  }
  if (scene.enabled("dunes")) {
    if (!dem_)
      throw InputError(fmt::format("{}: [dunes] needs [grains] enabled", scene.origin("dunes.enabled")));
    dunes_ = std::make_unique<DuneTracker>(dune_map_settings(scene, dem_->settings(), dem_->host_grains()));
    dunes_every_ = scene.real("dunes.every");
  }
}

double Simulation::next_dt() const {
  const double remaining = end_time_ - time_;
  if (!fluid_) return std::min(dt_, remaining);
  // The fluid's adaptive step, capped by run.dt; with grains, a whole number of DEM steps.
  double dt = fluid_->stable_dt(std::min(dt_, remaining));
  if (coupling_) dt = std::min(dt, coupling_->stable_dt());  // the lagged drag exchange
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
  if (coupling_) {
    auto phase = timer.scope("coupling");
    coupling_->feed_fluid();
  }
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
  if (coupling_) {
    auto phase = timer.scope("coupling");
    coupling_->sample_fluid(last_dt_);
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
  if (coupling_)
    for (const char* c : {"sediment_flux_m2_s", "fluid_force_on_grains_x", "fluid_force_on_grains_y",
                          "fluid_force_on_grains_z", "momentum_balance_error"})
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
  if (coupling_) {
    const auto& box = dem_->settings();
    const double bed_area = (box.box_hi[0] - box.box_lo[0]) * (box.box_hi[2] - box.box_lo[2]);
    row.push_back(kernels::dem::volume_flux_x(dem_->grains()) / bed_area);
    for (const double f : coupling_->grain_force()) row.push_back(f);
    row.push_back(coupling_->worst_balance_error());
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
  if (coupling_) {
    modules.push_back("coupling");
    r["coupling"] = coupling_results();
  }
  if (dunes_) {
    modules.push_back("dunes");
    nlohmann::ordered_json dunes = nlohmann::ordered_json::array();
    for (const DuneMeasure& m : last_dunes_) {
      auto length = [&](double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nullptr; };
      dunes.push_back({{"dune", m.name},
                       {"pile_tag", m.pile_tag},
                       {"grains", m.grains},
                       {"mass_kg", m.mass},
                       {"displacement_x_m", length(m.displacement_x)},
                       {"displacement_z_m", length(m.displacement_z)},
                       {"length_m", length(m.length)},
                       {"width_m", length(m.width)},
                       {"height_m", length(m.height)},
                       {"received_from_other_piles", m.received_from_other_piles},
                       {"lost_to_other_dunes", m.lost_to_other_dunes},
                       {"lost_at_outlet", m.lost_at_outlet}});
    }
    r["dunes"] = dunes;
  }
  r["modules"] = modules;
  return r;
}

nlohmann::ordered_json Simulation::coupling_results() const {
  const CouplingSettings& cs = coupling_->settings();
  auto seconds = [](const PhaseTimer& t, const char* name) {
    const auto found = t.phases().find(name);
    return found == t.phases().end() ? 0.0 : found->second.seconds;
  };
  auto total = [](const PhaseTimer& t) {
    double sum = 0;
    for (const auto& [name, p] : t.phases()) sum += p.seconds;
    return sum;
  };
  const PhaseTimer& ct = coupling_->timer();
  // The DEM's phases include the coupling's force kernel and its layout-change work.
  const double inside_dem = seconds(ct, "forces") + seconds(ct, "layout_change");
  const double coupling_s = total(ct), dem_s = total(dem_->timer()) - inside_dem;
  const double fluid_s = total(fluid_->timer());
  const double step_s = coupling_s + dem_s + fluid_s;
  nlohmann::ordered_json phases = nlohmann::ordered_json::object();
  for (const auto& [name, t] : ct.phases()) phases[name] = t.seconds;
  nlohmann::ordered_json r = {{"formulation", cs.volume_averaged ? "volume_averaged" : "paper"},
          {"drag", cs.drag == DragLaw::di_felice ? "di_felice" : "schiller_naumann"},
          {"voidage", cs.voidage},
          {"pressure_force", cs.pressure_force},
          {"viscous_force", cs.viscous_force},
          {"virtual_mass", cs.virtual_mass},
          {"buoyancy", cs.buoyancy},
          {"filter_half_width_diameters", cs.filter_half_width},
          {"two_way", cs.two_way},
          {"dem_substeps_per_fluid_step",  // the mean: the adaptive fluid step varies
           fluid_->steps() > 0 ? static_cast<double>(dem_->steps()) / fluid_->steps() : 0.0},
          {"fluid_force_on_grains_n", coupling_->grain_force()},
          {"worst_momentum_balance_error", coupling_->worst_balance_error()},
          {"smallest_voidage", coupling_->smallest_voidage()},
          {"implicit_drag", cs.implicit_drag},
          {"implicit_drag_force_n", coupling_->implicit_drag_force()},
          {"worst_implicit_drag_ratio", coupling_->worst_implicit_drag_ratio()},
          {"shortest_drag_time_s", coupling_->shortest_drag_time()},
          {"fluid_dt_limit_of_drag_exchange_s",
           std::isfinite(coupling_->stable_dt()) ? nlohmann::ordered_json(coupling_->stable_dt()) : nullptr},
          {"dem_dt_over_shortest_drag_time",
           coupling_->shortest_drag_time() > 0 ? dem_->settings().dt / coupling_->shortest_drag_time()
                                               : 0.0},
          {"phase_seconds", phases},
          {"cost_split_s",
           {{"dem", dem_s},
            {"fluid", fluid_s},
            {"projection", seconds(ct, "projection") + seconds(ct, "layout_change")},
            {"interpolation", seconds(ct, "interpolation")},
            {"forces", seconds(ct, "forces")},
            {"balance_check", seconds(ct, "balance")}}},
          {"coupling_fraction_of_step", step_s > 0 ? coupling_s / step_s : 0.0}};
  if (fluid_->settings().volume_averaged) {
    // The grains' pressure and viscous forces, which the volume-averaged fluid carries itself,
    // and its variable-coefficient pressure solves (three per fluid step).
    const PressureSolveStatistics& p = fluid_->pressure_solves();
    r["unexchanged_force_on_grains_n"] = coupling_->grain_unexchanged_force();
    r["pressure_solve"] = {
        {"solves", p.solves},
        {"mean_iterations", p.solves > 0 ? static_cast<double>(p.iterations) / p.solves : 0.0},
        {"most_iterations", p.most_iterations},
        {"worst_relative_residual", p.worst_residual},
        {"tolerance", fluid_->settings().pressure_tolerance}};
  }
  return r;
}

std::string Simulation::dune_rows_due() {
  if (!dunes_) return "";
  if (time_ < dunes_next_ * (1 - 1e-12) && !finished()) return "";
  last_dunes_ = dunes_->measure(dem_->host_grains());
  // The next multiple of dunes.every after now: rows stay on the cadence's grid.
  dunes_next_ = (std::floor(time_ / dunes_every_ + 1e-9) + 1) * dunes_every_;
  return DuneTracker::csv_rows(time_, last_dunes_);
}

std::string Simulation::module_names() const {
  std::string names;
  for (const auto& [built, name] : {std::pair{dem_ != nullptr, "grains"},
                                    std::pair{fluid_ != nullptr, "fluid"},
                                    std::pair{coupling_ != nullptr, "coupling"},
                                    std::pair{dunes_ != nullptr, "dunes"}})
    if (built) names += (names.empty() ? "" : ",") + std::string(name);
  return names;
}

void Simulation::save(CheckpointWriter& out) const {
  out.text("simulation.modules", module_names());
  out.value("simulation.time", time_);
  out.value("simulation.steps", steps_);
  out.value("simulation.last_dt", last_dt_);
  out.value("simulation.cell_steps", cell_steps_);
  out.value("simulation.particle_steps", particle_steps_);
  out.value("simulation.slow_since", slow_since_);
  out.value("simulation.settled", settled_);
  if (dem_) dem_->save(out);
  if (fluid_) {
    fluid_->save(out);
    statistics_->save(out);
  }
  if (coupling_) coupling_->save(out);
  if (dunes_) {
    out.value("simulation.dunes_next", dunes_next_);
    dunes_->save(out);
  }
}

void Simulation::restore(CheckpointReader& in) {
  const std::string modules = in.text("simulation.modules");
  if (modules != module_names())
    throw InputError(fmt::format("checkpoint '{}' holds the modules '{}', this scene builds '{}'",
                                 in.path(), modules, module_names()));
  time_ = in.value<double>("simulation.time");
  steps_ = in.value<long long>("simulation.steps");
  last_dt_ = in.value<double>("simulation.last_dt");
  cell_steps_ = in.value<long long>("simulation.cell_steps");
  particle_steps_ = in.value<long long>("simulation.particle_steps");
  slow_since_ = in.value<double>("simulation.slow_since");
  settled_ = in.value<bool>("simulation.settled");
  if (dem_) dem_->restore(in);
  if (fluid_) {
    fluid_->restore(in);
    statistics_->restore(in);
  }
  if (coupling_) coupling_->restore(in);
  if (dunes_) {
    dunes_next_ = in.value<double>("simulation.dunes_next");
    dunes_->restore(in);
  }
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
