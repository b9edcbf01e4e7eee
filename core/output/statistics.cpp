// The channel statistics output (see statistics.hpp).
#include "core/output/statistics.hpp"

#include "core/system/parallel.hpp"

#include <filesystem>

namespace barchan {

void StatisticsOutput::close(const Simulation&) {
  if (parallel::is_root() && statistics_.samples() > 0)
    statistics_.write_csv((std::filesystem::path(dir_) / "fluid_statistics.csv").string(),
                          fluid_.settings().viscosity);
}

void StatisticsOutput::report(nlohmann::ordered_json& results) const {
  const double nu = fluid_.settings().viscosity, ut = statistics_.friction_velocity(nu);
  nlohmann::ordered_json& fluid = results["fluid"];
  // Wall units from the time-averaged friction velocity once there are samples.
  if (statistics_.samples() > 0) fluid["first_cell_y_plus"] = fluid_.grid().y_face()[1] * ut / nu;
  fluid["statistics_samples"] = statistics_.samples();
  fluid["friction_velocity_mean_m_s"] = ut;
  fluid["re_tau"] = ut * fluid_.half_height() / nu;
}

}  // namespace barchan
