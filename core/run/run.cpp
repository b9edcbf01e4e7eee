// The run driver of run.hpp: the outputs of a run, the time loop that steps the Simulation and
// writes them, and the final summary, for a fresh and for a resumed run.
#include "core/run/run.hpp"

#include "base/errors.hpp"
#include "core/input/scene.hpp"
#include "core/input/simulation_scene.hpp"
#include "core/io/archive.hpp"
#include "core/io/output_files.hpp"
#include "core/io/run_log.hpp"
#include "core/output/checkpoints.hpp"
#include "core/output/dunes.hpp"
#include "core/output/exchange.hpp"
#include "core/output/snapshots.hpp"
#include "core/output/statistics.hpp"
#include "core/output/timeseries.hpp"
#include "core/output/windows.hpp"
#include "core/run/progress.hpp"
#include "core/simulation/simulation.hpp"
#include "core/system/build_info.hpp"
#include "core/system/parallel.hpp"
#include "core/system/phase_timer.hpp"
#include "core/system/signals.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cmath>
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
  CheckpointHeader header;      // the scene as the run first wrote it, and the wall time before
  std::string checkpoint;       // the file resumed from (empty: a new run)
  bool same_directory = false;  // continuing in the checkpoint's own directory
  long long step = 0;
  double time = 0;
  double progress_interval_s = 10;  // run.progress_interval
  bool resumed() const { return !checkpoint.empty(); }
};

// exchange.csv's output, reading the map of `dunes` (which writes before it after each step).
std::unique_ptr<ExchangeOutput> exchange_output(const Scene& scene, const Simulation& simulation,
                                                const DunesOutput& dunes) {
  // Motion states are kept by grain id; ids never grow during a run (no insertion after the
  // start), so one above the largest id at the start holds them all.
  const HostGrains g = simulation.dem()->host_grains();
  std::int64_t ids = 0;
  for (const std::int64_t id : g.id) ids = std::max(ids, id + 1);
  const auto grains = static_cast<std::int64_t>(g.size());
  if (ids > 4 * grains + 1024)
    throw InputError(fmt::format(
        "{}: [motion] keeps a state per grain id, and the ids run to {} for {} grains; renumber "
        "the grains of the initial state",
        scene.origin("motion.enabled"), ids - 1, grains));
  // Track points between two reads (one per grain and cadence tick; a read at every dune map).
  const MotionSettings motion = motion_settings_from_scene(scene, simulation.fluid());
  const std::int64_t ticks =
      motion.track_every > 0
          ? static_cast<std::int64_t>(std::floor(scene.real("dunes.every") / motion.track_every)) +
                2
          : 0;
  return std::make_unique<ExchangeOutput>(dunes, motion, track_settings_from_scene(scene), ids,
                                          std::max<std::int64_t>(4096, grains), ticks * grains);
}

// The outputs of a run, in the order they write after each step and close at the end
// (checkpoints after the others, so that a checkpoint holds their state at its step; the final
// state before the statistics, so that it is written even when they cannot be).
void add_outputs(OutputList& outputs, const OutputSettings& s, const Scene& scene,
                 Simulation& simulation, const CheckpointHeader& header) {
  outputs.push_back(std::make_unique<TimeseriesOutput>(s.timeseries_every));
  if (s.dunes) {
    auto dunes = std::make_unique<DunesOutput>(
        dune_map_settings_from_scene(scene, *simulation.dem()), s.dunes_every);
    const DunesOutput& tracker = *dunes;
    outputs.push_back(std::move(dunes));
    if (s.motion) {
      auto exchange = exchange_output(scene, simulation, tracker);
      const ExchangeOutput& motion = *exchange;
      outputs.push_back(std::move(exchange));
      if (s.windows)
        outputs.push_back(std::make_unique<WindowsOutput>(
            window_settings_from_scene(scene), tracker, motion, motion.motion().id_capacity(),
            simulation.fluid(), scene.integer("windows.flow_every"),
            scene.origin("windows.enabled")));
    }
  }
  outputs.push_back(std::make_unique<SnapshotsOutput>(s.snapshot_every, s.snapshot_every_origin));
  outputs.push_back(std::make_unique<FinalStateOutput>());
  if (simulation.fluid())
    outputs.push_back(std::make_unique<StatisticsOutput>(*simulation.fluid(), s.statistics_from,
                                                         s.statistics_every));
  outputs.push_back(std::make_unique<CheckpointOutput>(
      simulation, outputs, header, s.checkpoint_every_s, s.checkpoint_every_steps));
}

// Opens log.txt with the run's identity, and writes scene.toml into a new run directory.
void open_run(RunLog& log, const Scene& scene, const std::string& dir, const Start& start) {
  log.open((fs::path(dir) / "log.txt").string(), start.same_directory);
  log.line(version_string());
  log.line(fmt::format("scene '{}' from {}, output in {}", scene.name(), scene.source(), dir));
  if (start.resumed())
    log.line(fmt::format("resumed from {} at step {}, t = {:g} s", start.checkpoint, start.step,
                         start.time));
  for (const auto& [label, value] : build_info()) log.line(fmt::format("  {}: {}", label, value));
  if (parallel::is_root() && !start.same_directory)
    write_file_atomically((fs::path(dir) / "scene.toml").string(), start.header.scene_text);
}

// The outputs with the step each last wrote at, written when due.
class OutputSchedule {
 public:
  OutputSchedule(const OutputList& outputs, const Start& start)
      : outputs_(outputs), last_step_(outputs.size(), start.resumed() ? start.step : -1) {}

  void write_due(const Simulation& simulation, const RunMoment& now, PhaseTimer& timer) {
    for (std::size_t i = 0; i < outputs_.size(); ++i)
      if (last_step_[i] != now.step && outputs_[i]->due(simulation, now))
        write(i, simulation, now, timer);
  }
  void write_at_end(const Simulation& simulation, const RunMoment& now, PhaseTimer& timer) {
    for (std::size_t i = 0; i < outputs_.size(); ++i)
      if (outputs_[i]->due_at_end(last_step_[i] == now.step)) write(i, simulation, now, timer);
  }

 private:
  void write(std::size_t i, const Simulation& simulation, const RunMoment& now, PhaseTimer& timer) {
    auto phase = timer.scope(outputs_[i]->phase());
    outputs_[i]->write(simulation, now);
    last_step_[i] = now.step;
  }

  const OutputList& outputs_;
  std::vector<long long> last_step_;
};

// The time loop: step, then the outputs that are due, then the stop checks. Returns the signal
// that stopped it (0: the run finished).
int time_loop(Simulation& simulation, const OutputList& outputs, const std::string& dir,
              const Start& start, RunLog& log, PhaseTimer& timer) {
  const auto now = [&] {
    return RunMoment{simulation.time(), simulation.steps(), log.elapsed_s()};
  };
  for (const auto& output : outputs)
    output->start(simulation,
                  {dir, &log, start.resumed(), start.same_directory, start.step, start.time});
  OutputSchedule schedule(outputs, start);
  if (!start.resumed()) schedule.write_due(simulation, now(), timer);  // the state at t = 0
  Progress progress(simulation.end_time(), start.progress_interval_s, log, start.step, start.time);
  while (!simulation.finished() && !parallel::any(signals::stop_signal() != 0)) {
    simulation.step(timer);
    schedule.write_due(simulation, now(), timer);
    progress.update(simulation.steps(), simulation.time());
  }
  progress.finish();
  // At the end too, interrupted or not: the latest checkpoint is the run's last state.
  schedule.write_at_end(simulation, now(), timer);
  if (simulation.settled_since() >= 0)
    log.line(
        fmt::format("grains settled: every grain slower than grains.settled_speed since "
                    "t = {:g} s; the run ends at t = {:g} s",
                    simulation.settled_since(), simulation.time()));
  for (const auto& output : outputs) output->close(simulation);
  return signals::stop_signal();
}

// summary.json: the run's status, steps, wall time, phases, rates, and the results the
// Simulation's modules and the outputs report.
nlohmann::ordered_json run_summary(const Scene& scene, const Simulation& simulation,
                                   const OutputList& outputs, const Start& start,
                                   const PhaseTimer& timer, double wall_s, long long particle_steps,
                                   long long cell_steps) {
  nlohmann::ordered_json results = simulation.results();
  for (const auto& output : outputs) output->report(results);
  nlohmann::ordered_json summary = {
      {"status", "ok"},
      {"scene", scene.name()},
      {"scene_file", fs::absolute(scene.source()).string()},
      {"steps", simulation.steps()},
      {"sim_time", simulation.time()},
      {"wall_s", wall_s},
      {"phases", timer.to_json(wall_s)},
      {"phases_fenced", PhaseTimer::fencing()},
      {"particle_steps_per_s", rate(particle_steps, wall_s)},
      {"cell_steps_per_s", rate(cell_steps, wall_s)},
      {"ranks", parallel::size()},
      {"results", results},
      {"build", build_info_json()},
  };
  // The whole run's steps and time above; the wall time and rates are this process's.
  if (start.resumed())
    summary["resumed"] = {{"checkpoint", start.checkpoint},
                          {"at_step", start.step},
                          {"at_sim_time", start.time},
                          {"wall_s_before", start.header.wall_s_before},
                          {"wall_s_total", start.header.wall_s_before + wall_s}};
  return summary;
}

// How the run is spread over the MPI ranks (collective; nothing on one rank): the grains'
// sub-domains with each rank's grains and ghosts, or why they replicate; the fluid's cells.
std::vector<std::string> distribution_lines(const Simulation& simulation) {
  const int ranks = parallel::size();
  std::vector<std::string> lines;
  if (ranks == 1) return lines;
  if (const DemEngine* dem = simulation.dem(); dem && dem->decomposed()) {
    std::vector<double> owned(ranks, 0.0), ghosts(ranks, 0.0);  // exact below 2^53
    owned[parallel::rank()] = dem->grains().count;
    ghosts[parallel::rank()] = dem->grains().ghosts;
    parallel::sum_in_place(owned);
    parallel::sum_in_place(ghosts);
    std::vector<std::string> per_rank;
    for (int r = 0; r < ranks; ++r)
      per_rank.push_back(fmt::format(", {:.0f} grains and {:.0f} ghosts", owned[r], ghosts[r]));
    const std::vector<std::string> parts = dem->decomposition().describe(per_rank);
    lines.push_back(fmt::format("grains: decomposed in space across {} ranks, {}, imbalance {:.3f}",
                                ranks, parts[0], dem->imbalance()));
    for (std::size_t k = 1; k < parts.size(); ++k) lines.push_back("  " + parts[k]);
  } else if (dem) {
    lines.push_back(fmt::format(
        "grains: replicated, every one of the {} ranks steps all {} grains (sleeping grains do "
        "not decompose yet)",
        ranks, dem->total_grains()));
  }
  if (const FluidSolver* fluid = simulation.fluid()) {
    const FluidSlabs& slabs = fluid->slabs();
    const auto& g = slabs.whole();
    if (!slabs.decomposed()) {
      lines.push_back(
          fmt::format("fluid: replicated, every one of the {} ranks steps all {} cells ({})", ranks,
                      fluid->grid().cells(), slabs.kept_whole_because()));
    } else {
      // The imbalance of the most cells on a rank against the mean.
      long long most = 0;
      for (int r = 0; r < ranks; ++r)
        most = std::max(most, static_cast<long long>(slabs.planes(slabs.x_part(r))) *
                                  slabs.depth(slabs.z_part(r)));
      const std::string cut = slabs.pencils()
                                  ? fmt::format("{} x {} pencils", slabs.x_parts(), slabs.z_parts())
                                  : fmt::format("{} x slabs", ranks);
      lines.push_back(
          fmt::format("fluid: {} of {} x {} x {} cells, imbalance {:.3f}, Poisson "
                      "solve: {}",
                      cut, g.nx, g.ny, g.nz, most * ranks / (static_cast<double>(g.nx) * g.nz),
                      fluid->poisson_name()));
      for (int r = 0; r < ranks; ++r) {
        const int p = slabs.x_part(r), q = slabs.z_part(r);
        const int i0 = slabs.first_plane(p), n = slabs.planes(p);
        const int k0 = slabs.first_cell(q), d = slabs.depth(q);
        const std::string z_part = slabs.pencils()
                                       ? fmt::format(", z cells {}-{} (z in [{:.6g}, {:.6g}] m)",
                                                     k0 + 1, k0 + d, k0 * g.dz, (k0 + d) * g.dz)
                                       : "";
        lines.push_back(fmt::format(
            "  rank {}: x planes {}-{} (x in [{:.6g}, {:.6g}] m){}, {} cells", r, i0 + 1, i0 + n,
            i0 * g.dx, (i0 + n) * g.dx, z_part, static_cast<long long>(n) * g.ny * d));
      }
    }
  }
  return lines;
}

int run_loop(const Scene& scene, Simulation& simulation, const OutputList& outputs,
             const std::string& dir, const Start& start) {
  RunLog log;
  PhaseTimer::set_fencing(scene.boolean("run.profile"));
  PhaseTimer timer;
  std::string status = "ok", error_message;
  int exit_code = 0;
  const long long particle_steps_at_start = simulation.particle_steps();
  const long long cell_steps_at_start = simulation.cell_steps();
  signals::install_stop_handlers();
  try {
    open_run(log, scene, dir, start);
    for (const std::string& line : distribution_lines(simulation)) log.line(line);
    if (const int sig = time_loop(simulation, outputs, dir, start, log, timer); sig != 0) {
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
  nlohmann::ordered_json summary =
      run_summary(scene, simulation, outputs, start, timer, wall_s,
                  simulation.particle_steps() - particle_steps_at_start,
                  simulation.cell_steps() - cell_steps_at_start);
  summary["status"] = status;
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
  Start start;
  start.header = {fs::absolute(scene.source()).string(), scene.resolved_toml(), 0};
  OutputList outputs;
  const OutputSettings settings = output_settings_from_scene(scene);
  start.progress_interval_s = settings.progress_interval_s;
  add_outputs(outputs, settings, scene, simulation, start.header);
  prepare_on_root(dir, options.overwrite);
  return run_loop(scene, simulation, outputs, dir, start);
}

std::vector<std::string> scene_distribution_lines(const Scene& scene) {
  const Simulation simulation(scene);
  return distribution_lines(simulation);
}

int resume_run(const std::string& checkpoint, const std::optional<std::string>& out_dir) {
  Start start;
  const fs::path own = fs::absolute(checkpoint).parent_path();
  std::error_code ec;
  start.same_directory = !out_dir || fs::equivalent(*out_dir, own, ec);
  const std::string dir = start.same_directory ? own.string() : *out_dir;
  std::optional<Scene> scene;
  std::optional<Simulation> simulation;
  OutputList outputs;
  {  // the file's bytes are held only while they are read
    CheckpointReader in(checkpoint);
    Archive archive(in);
    start.header.serialize(archive);
    const std::string& source = start.header.scene_source;
    try {
      scene =
          Scene::parse(start.header.scene_text, source, fs::path(source).parent_path().string());
    } catch (const InputError& e) {
      throw InputError(fmt::format("checkpoint '{}': its scene does not load in this build: {}",
                                   checkpoint, e.what()));
    }
    start.checkpoint = fs::absolute(checkpoint).string();
    simulation.emplace(*scene);
    const OutputSettings settings = output_settings_from_scene(*scene);
    start.progress_interval_s = settings.progress_interval_s;
    add_outputs(outputs, settings, *scene, *simulation, start.header);
    serialize_run_state(archive, *simulation, outputs);
    in.finish();
  }
  start.step = simulation->steps();
  start.time = simulation->time();
  if (simulation->finished())
    throw InputError(
        fmt::format("checkpoint '{}' is of a run that ended at step {}, t = {:g} s: "
                    "nothing to resume",
                    checkpoint, start.step, start.time));

  if (!start.same_directory) {
    prepare_on_root(dir, false);
    return run_loop(*scene, *simulation, outputs, dir, start);
  }
  // Continuing the checkpoint's own run: never over a finished run or another scene's files.
  if (summary_status(own) == "ok")
    throw InputError(
        fmt::format("'{}' holds a finished run (summary.json: status ok) that "
                    "continued past this checkpoint; resume into a new directory "
                    "with --out",
                    own.string()));
  if (fs::exists(own / "scene.toml", ec) && slurp(own / "scene.toml") != start.header.scene_text)
    throw InputError(
        fmt::format("'{}' holds the output of another scene than checkpoint '{}' "
                    "(scene.toml differs); resume into a new directory with --out",
                    own.string(), checkpoint));
  check_writable(own.string());
  // Resumed from an earlier checkpoint than the latest: the latest is of the run abandoned here,
  // kept aside (not deleted) so the next checkpoint does not rotate it into
  // checkpoint.previous.bin.
  const fs::path latest = own / checkpoint_file;
  if (parallel::is_root() && fs::exists(latest, ec) &&
      !fs::equivalent(latest, fs::absolute(checkpoint), ec)) {
    const fs::path aside = own / "checkpoint.abandoned.bin";
    fs::rename(latest, aside, ec);
    if (ec)
      throw RunError(fmt::format("cannot move '{}' aside to '{}': {}", latest.string(),
                                 aside.string(), ec.message()));
  }
  return run_loop(*scene, *simulation, outputs, dir, start);
}

}  // namespace barchan
