// The run driver of run.hpp: the time loop with its diagnostics, progress and final summary.
#include "core/run.hpp"

#include "core/build_info.hpp"
#include "core/errors.hpp"
#include "core/output_files.hpp"
#include "core/parallel.hpp"
#include "core/phase_timer.hpp"
#include "core/progress.hpp"
#include "core/run_log.hpp"
#include "core/scene.hpp"
#include "core/signals.hpp"
#include "core/simulation.hpp"
#include "core/snapshots.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>

namespace fs = std::filesystem;

namespace barchan {

namespace {

void prepare_on_root(const std::string& dir, bool overwrite) {
  std::string failure;
  if (parallel::is_root()) {
    try {
      prepare_output_directory(dir, overwrite);
    } catch (const InputError& e) {
      failure = e.what();
    }
  }
  if (parallel::any(!failure.empty()))
    throw InputError(failure.empty() ? "output directory could not be prepared on rank 0"
                                     : failure);
}

nlohmann::ordered_json rate(long long item_steps, double seconds) {
  if (item_steps <= 0 || seconds <= 0) return nullptr;
  return static_cast<double>(item_steps) / seconds;
}

}  // namespace

int run_scene(const Scene& scene, const RunOptions& options) {
  Simulation simulation(scene);
  const std::string dir = options.out_dir.value_or((fs::path("out") / scene.name()).string());
  Snapshots snapshots(scene, dir);
  prepare_on_root(dir, options.overwrite);

  RunLog log;
  PhaseTimer timer;
  TimeSeriesWriter timeseries;
  CsvFile dunes;
  std::string status = "ok", error_message;
  int exit_code = 0;

  signals::install_stop_handlers();
  try {
    log.open((fs::path(dir) / "log.txt").string());
    log.line(version_string());
    log.line(fmt::format("scene '{}' from {}, output in {}", scene.name(), scene.source(), dir));
    for (const auto& [label, value] : build_info()) log.line(fmt::format("  {}: {}", label, value));
    if (parallel::is_root()) {
      write_file_atomically((fs::path(dir) / "scene.toml").string(), scene.resolved_toml());
      timeseries.open((fs::path(dir) / "timeseries.csv").string(), simulation.timeseries_columns());
      if (simulation.tracks_dunes())
        dunes.open((fs::path(dir) / "dunes.csv").string(), DuneTracker::csv_header());
    }
    dunes.append(simulation.dune_rows_due());  // the initial piles
    const long long every = scene.integer("output.timeseries_every");
    Progress progress(simulation.end_time(), scene.real("run.progress_interval"), log);
    snapshots.after_step(simulation, timer);  // t = 0
    while (!simulation.finished()) {
      if (parallel::any(signals::stop_signal() != 0)) break;
      simulation.step(timer);
      if (simulation.steps() % every == 0 || simulation.finished()) {
        auto phase = timer.scope("output");
        timeseries.row(simulation.timeseries_row());
      }
      if (simulation.tracks_dunes()) {
        auto phase = timer.scope("dunes");
        dunes.append(simulation.dune_rows_due());
      }
      snapshots.after_step(simulation, timer);
      progress.update(simulation.steps(), simulation.time());
    }
    progress.finish();
    timeseries.flush();
    dunes.flush();
    snapshots.at_end(simulation, timer);
    if (snapshots.written() > 0)
      log.line(
          fmt::format("{} snapshots in {}/snapshots (its .xmf files open the series in ParaView)",
                      snapshots.written(), dir));
    if (simulation.settled_since() >= 0)
      log.line(
          fmt::format("grains settled: every grain slower than grains.settled_speed since "
                      "t = {:g} s; the run ends at t = {:g} s",
                      simulation.settled_since(), simulation.time()));
    if (parallel::is_root()) simulation.write_final_state(dir);
    if (const int sig = signals::stop_signal(); sig != 0) {
      status = "interrupted";
      exit_code = 128 + sig;
      log.line(fmt::format("interrupted by signal {} at step {}, t = {:g} s", sig,
                           simulation.steps(), simulation.time()));
    }
  } catch (const std::exception& e) {
    status = "error";
    error_message = e.what();
    exit_code = exit_run_error;
    if (parallel::is_root()) std::fprintf(stderr, "barchan: error: %s\n", e.what());
    try {
      log.line("error: " + error_message);
    } catch (const std::exception&) {
      // the log itself is what failed; the summary below still records the error
    }
  }

  const double wall_s = log.elapsed_s();
  nlohmann::ordered_json summary = {
      {"status", status},
      {"scene", scene.name()},
      {"scene_file", fs::absolute(scene.source()).string()},
      {"steps", simulation.steps()},
      {"sim_time", simulation.time()},
      {"wall_s", wall_s},
      {"phases", timer.to_json(wall_s)},
      {"particle_steps_per_s", rate(simulation.particle_steps(), wall_s)},
      {"cell_steps_per_s", rate(simulation.cell_steps(), wall_s)},
      {"ranks", parallel::size()},
      {"results", simulation.results()},
      {"build", build_info_json()},
  };
  if (!error_message.empty()) summary["error"] = error_message;
  if (parallel::is_root()) {
    try {
      write_file_atomically((fs::path(dir) / "summary.json").string(), summary.dump(2) + "\n");
    } catch (const RunError& e) {
      std::fprintf(stderr, "barchan: error: %s\n", e.what());
      return exit_run_error;
    }
    if (status == "ok")
      log.line(fmt::format("done: {} steps, t = {:g} s, {:.3f} s wall", simulation.steps(),
                           simulation.time(), wall_s));
  }
  return exit_code;
}

}  // namespace barchan
