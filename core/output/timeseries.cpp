// The timeseries.csv output (see timeseries.hpp).
#include "core/output/timeseries.hpp"

#include "core/io/run_log.hpp"
#include "core/simulation/simulation.hpp"
#include "core/system/parallel.hpp"

#include <fmt/format.h>

#include <filesystem>

namespace barchan {

void TimeseriesOutput::start(const Simulation& simulation, const OutputStart& start) {
  if (!parallel::is_root()) return;
  const std::string path = (std::filesystem::path(start.dir) / "timeseries.csv").string();
  if (!start.same_directory) {
    file_.open(path, columns(simulation));
    return;
  }
  const long long dropped = file_.open_after_step(path, columns(simulation), start.step);
  if (dropped > 0)
    start.log->line(
        fmt::format("timeseries.csv: {} rows after step {} dropped (they are "
                    "computed again)",
                    dropped, start.step));
}

bool TimeseriesOutput::due(const Simulation& simulation, const RunMoment& now) const {
  return cadence_.due(now) || simulation.finished();
}

void TimeseriesOutput::write(const Simulation& simulation, const RunMoment&) {
  file_.row(row(simulation));
}

std::vector<std::string> TimeseriesOutput::columns(const Simulation& simulation) {
  std::vector<std::string> columns{"step", "time", "dt"};
  if (simulation.dem())
    for (const char* c : {"grains", "grains_removed", "grain_kinetic_energy", "max_grain_speed",
                          "max_overlap_ratio", "neighbour_rebuilds"})
      columns.emplace_back(c);
  if (simulation.fluid())
    for (const char* c : {"fluid_cfl", "bulk_velocity", "mean_pressure_gradient",
                          "friction_velocity", "fluid_kinetic_energy", "divergence"})
      columns.emplace_back(c);
  if (simulation.coupling())
    for (const char* c :
         {"bed_averaged_flux_m2_s", "fluid_force_on_grains_x", "fluid_force_on_grains_y",
          "fluid_force_on_grains_z", "momentum_balance_error"})
      columns.emplace_back(c);
  return columns;
}

std::vector<double> TimeseriesOutput::row(const Simulation& simulation) {
  std::vector<double> row{static_cast<double>(simulation.steps()), simulation.time(),
                          simulation.last_dt()};
  if (const DemEngine* dem = simulation.dem()) {
    row.push_back(static_cast<double>(dem->total_grains()));
    row.push_back(static_cast<double>(dem->removed_grains()));
    row.push_back(dem->kinetic_energy());
    row.push_back(dem->max_speed());
    row.push_back(dem->max_overlap_ratio());
    row.push_back(static_cast<double>(dem->rebuilds()));
  }
  if (const FluidSolver* fluid = simulation.fluid()) {
    row.push_back(fluid->cfl(simulation.last_dt()));
    row.push_back(fluid->bulk_velocity());
    row.push_back(fluid->mean_pressure_gradient());
    row.push_back(fluid->friction_velocity());
    row.push_back(fluid->kinetic_energy());
    row.push_back(fluid->last_divergence());
  }
  if (const Coupling* coupling = simulation.coupling()) {
    const auto& box = simulation.dem()->settings();
    const double bed_area = (box.box_hi[0] - box.box_lo[0]) * (box.box_hi[2] - box.box_lo[2]);
    row.push_back(simulation.dem()->volume_flux_x() / bed_area);
    for (const double f : coupling->grain_force()) row.push_back(f);
    row.push_back(coupling->worst_balance_error());
  }
  return row;
}

}  // namespace barchan
