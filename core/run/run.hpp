// `barchan run`: scene -> checked Simulation -> output directory -> the time loop -> summary.json,
// with checkpoints (checkpoint.hpp) at the scene's cadence, at the end and on SIGINT/SIGTERM; and
// `barchan resume`: a checkpoint -> the same loop, continued. Everything that can be checked is
// checked before the output directory is touched.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace barchan {

class Scene;

struct RunOptions {
  std::string scene_path;
  std::optional<std::string> out_dir;  // default: out/<scene name>
  std::vector<std::string> overrides;  // "section.key=value"
  bool overwrite = false;
};

// Runs `scene` (loaded from options.scene_path with options.overrides). Returns the process exit
// code: 0 ok, 1 run error, 128 + signal when interrupted. Input errors (a module that cannot be
// built, the output directory) are thrown as InputError before anything is written.
int run_scene(const Scene& scene, const RunOptions& options);

// Continues the run saved in `checkpoint`, bit for bit as if it had not stopped. Without
// `out_dir` (or with the checkpoint's own directory) into the checkpoint's directory: log.txt is
// appended to, timeseries.csv continues after the checkpoint's step, summary.json then describes
// the whole run; a directory whose run has finished is refused. With another `out_dir`: a new
// directory, as `barchan run` makes one, with the rows from the checkpoint's step on. Returns the
// exit code as run_scene; a checkpoint that cannot apply throws InputError before anything is
// written.
int resume_run(const std::string& checkpoint, const std::optional<std::string>& out_dir);

// How `scene` would be spread over the ranks of this launch, as log.txt's lines say it (built,
// not stepped; collective): its grains' sub-domains with their grains and ghosts, and its fluid.
// Nothing on one rank.
std::vector<std::string> scene_distribution_lines(const Scene& scene);

}  // namespace barchan
