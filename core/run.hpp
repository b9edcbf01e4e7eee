// `barchan run`: scene -> checked Simulation -> output directory -> the time loop -> summary.json.
// Everything that can be checked is checked before the output directory is touched.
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

}  // namespace barchan
