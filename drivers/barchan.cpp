// barchan: the command-line driver. Parses the CLI of docs/running.md ("The driver"), starts MPI
// and Kokkos, and hands over to core/: run, resume, info, params. Exit 0 on success, 2 on bad
// input, 1 when a run fails.
#include "base/errors.hpp"
#include "base/kokkos_compat.hpp"
#include "core/input/scene.hpp"
#include "core/input/scene_schema.hpp"
#include "core/run/run.hpp"
#include "core/system/build_info.hpp"
#include "core/system/parallel.hpp"

#include <CLI/CLI.hpp>
#include <Kokkos_Core.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>
#include <optional>
#include <vector>

namespace {

void error_line(const std::string& message) {
  if (barchan::parallel::is_root()) std::fprintf(stderr, "barchan: error: %s\n", message.c_str());
}

// The build, and with a scene how it spreads over this launch's ranks (`distribution`).
void print_info(bool as_json, const barchan::Scene* scene,
                const std::vector<std::string>& distribution) {
  if (!barchan::parallel::is_root()) return;
  const int ranks = barchan::parallel::size();
  if (as_json) {
    nlohmann::ordered_json info = barchan::build_info_json();
    if (scene)
      info["scene"] = {{"name", scene->name()}, {"ranks", ranks}, {"distribution", distribution}};
    std::cout << info.dump(2) << "\n";
    return;
  }
  for (const auto& [label, value] : barchan::build_info())
    std::cout << label << ":" << std::string(18 - std::min<std::size_t>(17, label.size()), ' ')
              << value << "\n";
  if (!scene) return;
  std::cout << "scene:" << std::string(13, ' ') << scene->name() << " on " << ranks
            << (ranks == 1 ? " rank: nothing to spread" : " ranks") << "\n";
  for (const std::string& line : distribution) std::cout << line << "\n";
}

}  // namespace

// Kokkos' own options (--kokkos-...) go to Kokkos, everything else to our parser.
struct SplitArguments {
  std::vector<char*> ours, kokkos;
};

SplitArguments split_arguments(int argc, char** argv) {
  SplitArguments split;
  split.ours.push_back(argv[0]);
  split.kokkos.push_back(argv[0]);
  for (int i = 1; i < argc; ++i)
    (std::string(argv[i]).rfind("--kokkos-", 0) == 0 ? split.kokkos : split.ours)
        .push_back(argv[i]);
  return split;
}

int main(int argc, char** argv) {
  barchan::parallel::MpiSession mpi(argc, argv);
  SplitArguments arguments = split_arguments(argc, argv);

  CLI::App app{"barchan: CFD-DEM simulation of subaqueous barchan dunes, grain by grain"};
  app.set_version_flag("--version", barchan::version_string());
  app.require_subcommand(1);
  app.footer("Kokkos options (--kokkos-num-threads=N, --kokkos-device-id=N, ...) pass through.");

  barchan::RunOptions run_options;
  std::string out_dir;
  auto* run = app.add_subcommand("run", "run a scene");
  run->add_option("scene", run_options.scene_path, "scene file (TOML)")->required();
  run->add_option("--out", out_dir, "output directory (default: out/<scene name>)");
  run->add_option("--set", run_options.overrides, "override a scene key: section.key=value")
      ->take_all();
  run->add_flag("--overwrite", run_options.overwrite, "replace an earlier run's output directory");

  std::string checkpoint;
  auto* resume = app.add_subcommand("resume", "continue a run from a checkpoint");
  resume->add_option("checkpoint", checkpoint, "checkpoint file")->required();
  resume->add_option("--out", out_dir, "output directory");

  bool info_json = false;
  barchan::RunOptions info_scene;
  auto* info = app.add_subcommand(
      "info", "what this binary was built with; with a scene, how it spreads over the ranks");
  info->add_flag("--json", info_json, "print as JSON");
  info->add_option("scene", info_scene.scene_path,
                   "scene file (TOML): its grains' sub-domains and its fluid on this launch's "
                   "ranks (mpiexec -n N barchan info SCENE)");
  info->add_option("--set", info_scene.overrides, "override a scene key: section.key=value")
      ->take_all();

  app.add_subcommand("params", "print every scene key with its type, default, range and doc");

  try {
    app.parse(static_cast<int>(arguments.ours.size()), arguments.ours.data());
  } catch (const CLI::ParseError& e) {
    // --help and --version are "errors" with exit code 0 in CLI11.
    return barchan::parallel::is_root() ? app.exit(e) : (e.get_exit_code() == 0 ? 0 : 2);
  }

  if (app.got_subcommand("params")) {
    if (barchan::parallel::is_root())
      std::cout << barchan::schema_reference_markdown(barchan::scene_schema());
    return 0;
  }
  // A scene is checked before anything starts, Kokkos included.
  std::optional<barchan::Scene> scene;
  const barchan::RunOptions* scene_options = app.got_subcommand("run")        ? &run_options
                                             : !info_scene.scene_path.empty() ? &info_scene
                                                                              : nullptr;
  if (scene_options) {
    try {
      scene = barchan::Scene::load(scene_options->scene_path, scene_options->overrides);
    } catch (const barchan::InputError& e) {
      error_line(e.what());
      return barchan::exit_input_error;
    }
  }

  int kokkos_argc = static_cast<int>(arguments.kokkos.size());
  char** kokkos_argv = arguments.kokkos.data();
  Kokkos::ScopeGuard kokkos(kokkos_argc, kokkos_argv);
  if (app.got_subcommand("info")) {
    std::vector<std::string> distribution;
    if (scene) try {
        distribution = barchan::scene_distribution_lines(*scene);  // every rank
      } catch (const barchan::InputError& e) {
        error_line(e.what());
        return barchan::exit_input_error;
      }
    print_info(info_json, scene ? &*scene : nullptr, distribution);
    return 0;
  }
  if (!out_dir.empty()) run_options.out_dir = out_dir;
  try {
    if (app.got_subcommand("resume")) return barchan::resume_run(checkpoint, run_options.out_dir);
    return barchan::run_scene(*scene, run_options);
  } catch (const barchan::InputError& e) {
    error_line(e.what());
    return barchan::exit_input_error;
  } catch (const std::exception& e) {
    error_line(e.what());
    return barchan::exit_run_error;
  }
}
