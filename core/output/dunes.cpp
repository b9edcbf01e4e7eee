// The dunes.csv output (see dunes.hpp).
#include "core/output/dunes.hpp"

#include "core/io/run_log.hpp"
#include "core/simulation/simulation.hpp"
#include "core/system/parallel.hpp"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>

namespace barchan {

void DunesOutput::start(const Simulation&, const OutputStart& start) {
  if (!parallel::is_root()) return;
  const std::string path = (std::filesystem::path(start.dir) / "dunes.csv").string();
  if (!start.same_directory) {
    file_.open(path, DuneTracker::csv_header());
    return;
  }
  // dunes.csv prints its times to 12 digits: a relative slack far below one step.
  const long long dropped =
      file_.open_after(path, DuneTracker::csv_header(), start.time * (1 + 1e-10));
  if (dropped > 0)
    start.log->line(fmt::format(
        "dunes.csv: {} rows after step {} dropped (they are computed again)", dropped, start.step));
}

bool DunesOutput::due(const Simulation& simulation, const RunMoment& now) const {
  return cadence_.due(now) || simulation.finished();
}

void DunesOutput::write(const Simulation& simulation, const RunMoment& now) {
  last_ = tracker_.measure(simulation.dem()->host_grains(), now.time);
  file_.append(DuneTracker::csv_rows(now.time, last_));
  if (cadence_.due(now)) cadence_.passed(now);  // a row only for the finish keeps the grid
}

void DunesOutput::serialize(Archive& a) {
  cadence_.serialize(a, "dunes");
  tracker_.serialize(a);
}

void DunesOutput::report(nlohmann::ordered_json& results) const {
  nlohmann::ordered_json dunes = nlohmann::ordered_json::array();
  auto length = [](double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nullptr; };
  for (const DuneMeasure& m : last_)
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
                     {"lost_at_outlet", m.lost_at_outlet},
                     {"separation_m", length(m.separation)},
                     {"celerity_m_s", length(m.celerity)}});
  results["dunes"] = dunes;
  results["modules"].push_back("dunes");
}

}  // namespace barchan
