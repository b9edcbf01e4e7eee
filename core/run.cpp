// The run driver of run.hpp: the time loop with its diagnostics, progress, checkpoints and final
// summary, for a fresh and for a resumed run.
#include "core/run.hpp"

#include "core/build_info.hpp"
#include "core/checkpoint.hpp"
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
#include <fstream>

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

// Where the loop starts: step 0 of a new run, or a checkpoint.
struct Start {
  // The resolved scene as the run first wrote it (re-resolving a parsed resolved scene would lose
  // where each value came from).
  std::string scene_text;
  std::string checkpoint;       // the file resumed from (empty: a new run)
  bool same_directory = false;  // continuing in the checkpoint's own directory
  long long step = 0;
  double time = 0;
  double wall_s_before = 0;  // the wall seconds of the run before the checkpoint
  bool resumed() const { return !checkpoint.empty(); }
};

// DIR/checkpoint.bin, the one it replaces kept as DIR/checkpoint.previous.bin. Root only.
void write_checkpoint(const std::string& dir, const Scene& scene, const std::string& scene_text,
                      const Simulation& simulation, const Snapshots& snapshots, double wall_s) {
  CheckpointWriter out((fs::path(dir) / checkpoint_file).string());
  out.text("scene.source", fs::absolute(scene.source()).string());
  out.text("scene", scene_text);
  out.value("run.wall_s", wall_s);
  simulation.save(out);
  snapshots.save(out);
  out.commit((fs::path(dir) / previous_checkpoint_file).string());
}

int run_loop(const Scene& scene, Simulation& simulation, Snapshots& snapshots,
             const std::string& dir, const Start& start) {
  RunLog log;
  PhaseTimer timer;
  TimeSeriesWriter timeseries;
  CsvFile dunes;
  std::string status = "ok", error_message;
  int exit_code = 0;

  const long long particle_steps_at_start = simulation.particle_steps();
  const long long cell_steps_at_start = simulation.cell_steps();
  signals::install_stop_handlers();
  try {
    log.open((fs::path(dir) / "log.txt").string(), start.same_directory);
    log.line(version_string());
    log.line(fmt::format("scene '{}' from {}, output in {}", scene.name(), scene.source(), dir));
    if (start.resumed())
      log.line(fmt::format("resumed from {} at step {}, t = {:g} s", start.checkpoint, start.step,
                           start.time));
    for (const auto& [label, value] : build_info()) log.line(fmt::format("  {}: {}", label, value));
    if (parallel::is_root()) {
      const std::string series = (fs::path(dir) / "timeseries.csv").string();
      const std::string dune_table = (fs::path(dir) / "dunes.csv").string();
      if (start.same_directory) {
        const long long dropped =
            timeseries.open_after_step(series, simulation.timeseries_columns(), start.step);
        // dunes.csv prints its times to 12 digits: a relative slack far below one step.
        const double dunes_until = start.time * (1 + 1e-10);
        const long long dropped_dunes =
            simulation.tracks_dunes()
                ? dunes.open_after(dune_table, DuneTracker::csv_header(), dunes_until)
                : 0;
        if (dropped + dropped_dunes > 0)
          log.line(fmt::format("timeseries.csv, dunes.csv: {} and {} rows after step {} dropped "
                               "(they are computed again)",
                               dropped, dropped_dunes, start.step));
      } else {
        write_file_atomically((fs::path(dir) / "scene.toml").string(), start.scene_text);
        timeseries.open(series, simulation.timeseries_columns());
        if (simulation.tracks_dunes()) dunes.open(dune_table, DuneTracker::csv_header());
      }
    }
    dunes.append(simulation.dune_rows_due());  // the initial piles (a resumed run: none due)
    snapshots.after_step(simulation, timer);   // t = 0 (a resumed run: none due)
    const long long every = scene.integer("output.timeseries_every");
    const double checkpoint_every_s = scene.real("output.checkpoint_every");
    const long long checkpoint_every_steps = scene.integer("output.checkpoint_every_steps");
    long long checkpoint_step = start.resumed() ? start.step : -1;  // of the latest checkpoint
    double checkpoint_wall_s = 0;
    const auto checkpoint = [&] {
      auto phase = timer.scope("checkpoint");
      timeseries.flush();  // every row up to the checkpoint is on the disk with it
      const double began = log.elapsed_s();
      if (parallel::is_root()) {
        write_checkpoint(dir, scene, start.scene_text, simulation, snapshots,
                         start.wall_s_before + began);
        log.line(fmt::format("checkpoint at step {}, t = {:g} s: {} ({:.1f} MB, {:.2f} s)",
                             simulation.steps(), simulation.time(), checkpoint_file,
                             fs::file_size(fs::path(dir) / checkpoint_file) / 1e6,
                             log.elapsed_s() - began));
      }
      checkpoint_step = simulation.steps();
      checkpoint_wall_s = log.elapsed_s();
    };
    Progress progress(simulation.end_time(), scene.real("run.progress_interval"), log, start.step,
                      start.time);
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
      const bool due =
          (checkpoint_every_steps > 0 && simulation.steps() % checkpoint_every_steps == 0) ||
          (checkpoint_every_s > 0 && log.elapsed_s() - checkpoint_wall_s >= checkpoint_every_s);
      if (due && !simulation.finished()) checkpoint();  // the end writes its own below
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
    // At the end too, interrupted or not: the latest checkpoint is the run's last state.
    if (checkpoint_step != simulation.steps()) checkpoint();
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
      {"particle_steps_per_s", rate(simulation.particle_steps() - particle_steps_at_start, wall_s)},
      {"cell_steps_per_s", rate(simulation.cell_steps() - cell_steps_at_start, wall_s)},
      {"ranks", parallel::size()},
      {"results", simulation.results()},
      {"build", build_info_json()},
  };
  // The whole run's steps and time above; the wall time and rates are this process's.
  if (start.resumed())
    summary["resumed"] = {{"checkpoint", start.checkpoint},
                          {"at_step", start.step},
                          {"at_sim_time", start.time},
                          {"wall_s_before", start.wall_s_before},
                          {"wall_s_total", start.wall_s_before + wall_s}};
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

// The status in DIR/summary.json, empty when there is none.
std::string summary_status(const fs::path& dir) {
  std::ifstream in(dir / "summary.json");
  if (!in) return "";
  const auto summary = nlohmann::json::parse(in, nullptr, false);
  return summary.is_object() ? summary.value("status", std::string("unreadable")) : "unreadable";
}

std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

}  // namespace

int run_scene(const Scene& scene, const RunOptions& options) {
  Simulation simulation(scene);
  const std::string dir = options.out_dir.value_or((fs::path("out") / scene.name()).string());
  Snapshots snapshots(scene, dir);
  prepare_on_root(dir, options.overwrite);
  Start start;
  start.scene_text = scene.resolved_toml();
  return run_loop(scene, simulation, snapshots, dir, start);
}

int resume_run(const std::string& checkpoint, const std::optional<std::string>& out_dir) {
  Start start;
  const fs::path own = fs::absolute(checkpoint).parent_path();
  std::error_code ec;
  start.same_directory = !out_dir || fs::equivalent(*out_dir, own, ec);
  const std::string dir = start.same_directory ? own.string() : *out_dir;
  std::optional<Scene> scene;
  std::optional<Simulation> simulation;
  std::optional<Snapshots> snapshots;
  {  // the file's bytes are held only while they are read
    CheckpointReader in(checkpoint);
    const std::string source = in.text("scene.source");
    start.scene_text = in.text("scene");
    try {
      scene = Scene::parse(start.scene_text, source, fs::path(source).parent_path().string());
    } catch (const InputError& e) {
      throw InputError(fmt::format("checkpoint '{}': its scene does not load in this build: {}",
                                   checkpoint, e.what()));
    }
    start.checkpoint = fs::absolute(checkpoint).string();
    start.wall_s_before = in.value<double>("run.wall_s");
    simulation.emplace(*scene);
    simulation->restore(in);
    snapshots.emplace(*scene, dir);
    snapshots->restore(in, start.same_directory);
    in.finish();
  }
  start.step = simulation->steps();
  start.time = simulation->time();
  if (simulation->finished())
    throw InputError(fmt::format("checkpoint '{}' is of a run that ended at step {}, t = {:g} s: "
                                 "nothing to resume",
                                 checkpoint, start.step, start.time));

  if (!start.same_directory) {
    prepare_on_root(dir, false);
    return run_loop(*scene, *simulation, *snapshots, dir, start);
  }
  // Continuing the checkpoint's own run: never over a finished run or another scene's files.
  if (summary_status(own) == "ok")
    throw InputError(fmt::format("'{}' holds a finished run (summary.json: status ok) that "
                                 "continued past this checkpoint; resume into a new directory "
                                 "with --out",
                                 own.string()));
  if (fs::exists(own / "scene.toml", ec) && slurp(own / "scene.toml") != start.scene_text)
    throw InputError(fmt::format("'{}' holds the output of another scene than checkpoint '{}' "
                                 "(scene.toml differs); resume into a new directory with --out",
                                 own.string(), checkpoint));
  check_writable(own.string());
  // Resumed from an earlier checkpoint than the latest: the latest is of the run abandoned here,
  // kept aside (not deleted) so the next checkpoint does not rotate it into checkpoint.previous.bin.
  const fs::path latest = own / checkpoint_file;
  if (parallel::is_root() && fs::exists(latest, ec) &&
      !fs::equivalent(latest, fs::absolute(checkpoint), ec)) {
    const fs::path aside = own / "checkpoint.abandoned.bin";
    fs::rename(latest, aside, ec);
    if (ec)
      throw RunError(fmt::format("cannot move '{}' aside to '{}': {}", latest.string(),
                                 aside.string(), ec.message()));
  }
  return run_loop(*scene, *simulation, *snapshots, dir, start);
}

}  // namespace barchan
