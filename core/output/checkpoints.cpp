// Checkpoint and final-state outputs (see checkpoints.hpp).
#include "core/output/checkpoints.hpp"

#include "core/fluid/fluid_field.hpp"
#include "core/input/grain_scene.hpp"
#include "core/io/run_log.hpp"
#include "core/simulation/simulation.hpp"
#include "core/system/parallel.hpp"

#include <fmt/format.h>

#include <filesystem>

namespace fs = std::filesystem;

namespace barchan {

void serialize_run_state(Archive& a, Simulation& simulation, const OutputList& outputs) {
  simulation.serialize(a);
  for (const auto& output : outputs) output->serialize(a);
}

void CheckpointHeader::serialize(Archive& a) {
  a.text("scene.source", scene_source);
  a.text("scene", scene_text);
  a.value("run.wall_s", wall_s_before);
}

void CheckpointOutput::start(const Simulation&, const OutputStart& start) {
  dir_ = start.dir;
  log_ = start.log;
}

bool CheckpointOutput::due(const Simulation& simulation, const RunMoment& now) const {
  // Never at the start (the state of a new run is its scene), nor at the end (due_at_end).
  return now.step > 0 && !simulation.finished() && (steps_.due(now) || wall_.due(now));
}

void CheckpointOutput::write(const Simulation& simulation, const RunMoment& now) {
  for (const auto& output : outputs_) output->flush();  // every row so far is on the disk with it
  const double began = log_->elapsed_s();
  simulation_.gather_for_checkpoint();  // every rank
  if (parallel::is_root()) {
    CheckpointWriter out((fs::path(dir_) / checkpoint_file).string());
    Archive a(out);
    CheckpointHeader header = header_;
    header.wall_s_before += began;  // the run's wall seconds up to this checkpoint
    header.serialize(a);
    serialize_run_state(a, simulation_, outputs_);
    out.commit((fs::path(dir_) / previous_checkpoint_file).string());
    log_->line(fmt::format("checkpoint at step {}, t = {:g} s: {} ({:.1f} MB, {:.2f} s)",
                           simulation.steps(), simulation.time(), checkpoint_file,
                           fs::file_size(fs::path(dir_) / checkpoint_file) / 1e6,
                           log_->elapsed_s() - began));
  }
  RunMoment written = now;
  written.wall_s = log_->elapsed_s();  // the next is every_wall_s after this one was written
  wall_.passed(written);
}

void FinalStateOutput::close(const Simulation& simulation) {
  const HostGrains grains = simulation.dem() ? simulation.dem()->host_grains() : HostGrains();
  const kernels::fluid::HostVelocity velocity =
      simulation.fluid() ? simulation.fluid()->host_velocity() : kernels::fluid::HostVelocity();
  if (!parallel::is_root()) return;  // host_grains() and host_velocity() gather on every rank
  if (simulation.dem()) write_grain_state((fs::path(dir_) / "grains_final.csv").string(), grains);
  if (simulation.fluid())
    write_fluid_field((fs::path(dir_) / "fluid_final.field").string(), *simulation.fluid(),
                      velocity);
}

}  // namespace barchan
