// Checkpoints as an output: DIR/checkpoint.bin (the one it replaces kept as
// checkpoint.previous.bin) every output.checkpoint_every wall seconds and/or every
// output.checkpoint_every_steps steps, and at the end of the run, finished or interrupted.
// A checkpoint holds the scene, the wall time so far, the Simulation and every output's state, in
// the order of serialize_run_state, which `barchan resume` reads back through the same function.
#pragma once

#include "core/output/output.hpp"

#include <memory>
#include <string>
#include <vector>

namespace barchan {

using OutputList = std::vector<std::unique_ptr<Output>>;

// The latest checkpoint of a run in DIR, and the one before it.
inline constexpr const char* checkpoint_file = "checkpoint.bin";
inline constexpr const char* previous_checkpoint_file = "checkpoint.previous.bin";

// The records of a checkpoint after its header: the Simulation, then each output in list order.
void serialize_run_state(Archive& a, Simulation& simulation, const OutputList& outputs);

// The header records of a checkpoint: the scene file's path, the resolved scene text, and the
// wall seconds of the run before this process.
struct CheckpointHeader {
  std::string scene_source;
  std::string scene_text;
  double wall_s_before = 0;
  void serialize(Archive& a);
};

class CheckpointOutput final : public Output {
 public:
  // `simulation` and `outputs` (this one among them) outlive it.
  CheckpointOutput(Simulation& simulation, const OutputList& outputs, CheckpointHeader header,
                   double every_wall_s, long long every_steps)
      : simulation_(simulation),
        outputs_(outputs),
        header_(std::move(header)),
        wall_(Cadence::wall_time(every_wall_s)),
        steps_(Cadence::steps(every_steps)) {}

  const char* phase() const override { return "checkpoint"; }
  void start(const Simulation&, const OutputStart& start) override;
  // Not at the last step of a finished run: the end writes that one (due_at_end).
  bool due(const Simulation& simulation, const RunMoment& now) const override;
  void write(const Simulation& simulation, const RunMoment& now) override;
  bool due_at_end(bool written_now) const override { return !written_now; }

 private:
  Simulation& simulation_;
  const OutputList& outputs_;
  CheckpointHeader header_;
  Cadence wall_, steps_;
  std::string dir_;
  RunLog* log_ = nullptr;
};

// The run's final state, written at the end (finished or interrupted) into DIR: grains_final.csv
// with grains, fluid_final.field with the fluid (what later scenes start from).
class FinalStateOutput final : public Output {
 public:
  const char* phase() const override { return "final_state"; }  // it only closes
  void start(const Simulation&, const OutputStart& start) override { dir_ = start.dir; }
  void close(const Simulation& simulation) override;

 private:
  std::string dir_;
};

}  // namespace barchan
