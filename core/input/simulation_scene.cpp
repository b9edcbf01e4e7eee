// Scene -> the Simulation's modules and the outputs' settings (see simulation_scene.hpp).
#include "core/input/simulation_scene.hpp"

#include "base/errors.hpp"
#include "core/input/coupling_scene.hpp"
#include "core/input/fluid_scene.hpp"
#include "core/input/grain_scene.hpp"
#include "core/system/parallel.hpp"

#include <fmt/format.h>

namespace barchan {

SimulationSetup simulation_setup_from_scene(const Scene& scene) {
  SimulationSetup setup;
  RunTiming& t = setup.timing;
  t.end_time = scene.real("run.end_time");
  t.dt = scene.real("run.dt");
  t.max_steps = scene.integer("run.max_steps");
  if (t.dt > t.end_time)
    throw InputError(fmt::format("{}: run.dt ({:g} s) is larger than run.end_time ({:g} s)",
                                 scene.origin("run.dt"), t.dt, t.end_time));
  if (scene.enabled("grains")) {
    const HostGrains grains = initial_grains_from_scene(scene);
    setup.dem_substeps = dem_substeps(scene, grains);
    DemSettings dem = dem_settings_from_scene(scene, grains);
    // On several ranks the grains are decomposed in space (docs/numerics.md, "Spatial
    // decomposition of the DEM"), except sleeping grains, which do not decompose yet: they
    // replicate.
    if (parallel::size() > 1 && !dem.sleep.enabled) dem.distribution = GrainDistribution::spatial;
    setup.dem = std::make_unique<DemEngine>(dem, grains);
    t.settled_speed = scene.real("grains.settled_speed");
    t.settled_window = scene.real("grains.settled_window");
  }
  // The fluid is cut into x slabs on several ranks (fluid_scene.cpp); the coupling projects and
  // samples on the whole grid and exchanges with the slabs (docs/numerics.md).
  if (scene.enabled("fluid")) setup.fluid = fluid_solver_from_scene(scene);
  if (scene.enabled("coupling")) {
    if (!setup.dem || !setup.fluid)
      throw InputError(fmt::format("{}: [coupling] needs both [grains] and [fluid] enabled",
                                   scene.origin("coupling.enabled")));
    setup.coupling = coupling_settings_from_scene(scene);
  }
  if (scene.enabled("dunes") && !setup.dem)
    throw InputError(
        fmt::format("{}: [dunes] needs [grains] enabled", scene.origin("dunes.enabled")));
  return setup;
}

OutputSettings output_settings_from_scene(const Scene& scene) {
  OutputSettings s;
  s.timeseries_every = scene.integer("output.timeseries_every");
  s.checkpoint_every_s = scene.real("output.checkpoint_every");
  s.checkpoint_every_steps = scene.integer("output.checkpoint_every_steps");
  s.snapshot_every = scene.real("output.snapshot_every");
  s.snapshot_every_origin = scene.origin("output.snapshot_every");
  s.progress_interval_s = scene.real("run.progress_interval");
  if (scene.enabled("fluid")) {
    s.statistics_from = scene.real("fluid.statistics_from");
    s.statistics_every = scene.integer("fluid.statistics_every");
  }
  s.dunes = scene.enabled("dunes");
  if (s.dunes) s.dunes_every = scene.real("dunes.every");
  s.motion = scene.enabled("motion");
  s.windows = scene.enabled("windows");
  if (s.windows && !s.motion)
    throw InputError(
        fmt::format("{}: [windows] needs [motion] enabled (m_dot counts moving grains)",
                    scene.origin("windows.enabled")));
  if (s.motion && !s.dunes)
    throw InputError(fmt::format("{}: [motion] needs [dunes] enabled (exchange.csv names dunes)",
                                 scene.origin("motion.enabled")));
  return s;
}

TrackSettings track_settings_from_scene(const Scene& scene) {
  TrackSettings s;
  s.points = static_cast<int>(scene.integer("motion.track_points"));
  s.max_tracks = scene.integer("motion.track_max");
  return s;
}

MotionSettings motion_settings_from_scene(const Scene& scene, const FluidSolver* fluid) {
  MotionSettings s;
  s.debounce = scene.real("motion.debounce");
  s.track_every = scene.real("motion.track_every");
  if (scene.real("motion.speed") > 0) {
    s.threshold_speed = scene.real("motion.speed");
    return s;
  }
  double friction_velocity = scene.real("motion.friction_velocity");
  if (friction_velocity == 0 && fluid) friction_velocity = fluid->friction_velocity();
  if (!(friction_velocity > 0))
    throw InputError(fmt::format(
        "{}: [motion] needs a threshold: motion.speed, motion.friction_velocity, or a fluid "
        "moving at the start",
        scene.origin("motion.enabled")));
  s.threshold_speed = scene.real("motion.threshold") * friction_velocity;
  return s;
}

WindowSettings window_settings_from_scene(const Scene& scene) {
  WindowSettings s;
  s.slice_width = scene.real("windows.slice_width");
  s.histogram_bins = static_cast<int>(scene.integer("windows.histogram_bins"));
  const int n = scene.instances("window");
  if (n == 0)
    throw InputError(fmt::format("{}: [windows] needs at least one [[window]] table (start, end)",
                                 scene.origin("windows.enabled")));
  for (int table = 1; table <= n; ++table) {
    const std::string key = Scene::instance("window", table);
    const TimeWindow w{scene.real(key + ".start"), scene.real(key + ".end")};
    if (!(w.end > w.start))
      throw InputError(
          fmt::format("{}: [[window]] table {} ends at {:g} s, not after its start {:g} s",
                      scene.origin(key + ".end"), table, w.end, w.start));
    if (!s.windows.empty() && w.start < s.windows.back().end)
      throw InputError(fmt::format(
          "{}: [[window]] table {} starts at {:g} s, before the window before it ends ({:g} s); "
          "windows must come in order without overlapping",
          scene.origin(key + ".start"), table, w.start, s.windows.back().end));
    s.windows.push_back(w);
  }
  return s;
}

DuneMapSettings dune_map_settings_from_scene(const Scene& scene, const DemEngine& dem) {
  const HostGrains g = dem.host_grains();
  double diameters = 0;
  long long free_grains = 0;
  for (std::size_t i = 0; i < g.size(); ++i)
    if (!g.fixed[i]) {
      diameters += 2 * g.radius[i];
      ++free_grains;
    }
  if (free_grains == 0)
    throw InputError(fmt::format("{}: [dunes] needs free grains, and the scene has none",
                                 scene.origin("dunes.enabled")));
  const double d = diameters / static_cast<double>(free_grains);
  const DemSettings& dem_settings = dem.settings();
  DuneMapSettings s;
  s.cell = scene.real("dunes.cell") * d;
  s.min_height = scene.real("dunes.min_height") * d;
  s.min_grains = scene.integer("dunes.min_grains");
  s.celerity_window = scene.real("dunes.celerity_window");
  s.floor = dem_settings.box_lo[1];
  s.box_lo = dem_settings.box_lo;
  s.box_hi = dem_settings.box_hi;
  s.periodic_x = dem_settings.boundary[0] == GrainBoundary::periodic;
  s.periodic_z = dem_settings.boundary[2] == GrainBoundary::periodic;
  s.density = dem_settings.material.density;
  return s;
}

}  // namespace barchan
