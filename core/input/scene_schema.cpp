// The declarations of every scene section and key (see scene_schema.hpp), with the helpers that
// describe them to a user.
#include "core/input/scene_schema.hpp"

#include <fmt/format.h>

#include <cmath>
#include <sstream>

namespace barchan {

namespace {

constexpr double inf = std::numeric_limits<double>::infinity();

Range positive() {
  return Range{0.0, inf, false, true};
}
Range at_least(double lo) {
  return Range{lo, inf, true, true};
}

KeySpec real_key(std::string section, std::string name, std::optional<double> def, Range range,
                 std::string unit, std::string doc) {
  KeySpec k{
      std::move(section), std::move(name), ValueType::real_number, std::nullopt, false, range, {},
      std::move(unit),    std::move(doc)};
  if (def) k.default_value = *def;
  return k;
}

KeySpec integer_key(std::string section, std::string name, std::int64_t def, Range range,
                    std::string unit, std::string doc) {
  return KeySpec{
      std::move(section), std::move(name), ValueType::integer, SceneValue{def}, false, range, {},
      std::move(unit),    std::move(doc)};
}

KeySpec enabled_key(const std::string& section) {
  return KeySpec{section,
                 "enabled",
                 ValueType::boolean,
                 SceneValue{true},
                 false,
                 {},
                 {},
                 "",
                 "construct this module (a section that is absent counts as enabled = false)"};
}

KeySpec boolean_key(std::string section, std::string name, bool def, std::string doc) {
  return KeySpec{
      std::move(section), std::move(name), ValueType::boolean, SceneValue{def}, false, {}, {}, "",
      std::move(doc)};
}

KeySpec path_key(std::string section, std::string name, std::string doc) {
  return KeySpec{
      std::move(section), std::move(name), ValueType::path, std::nullopt, true, {}, {}, "",
      std::move(doc)};
}

KeySpec choice_key(std::string section, std::string name, std::string def,
                   std::vector<std::string> choices, std::string doc) {
  return KeySpec{std::move(section),
                 std::move(name),
                 ValueType::choice,
                 SceneValue{std::move(def)},
                 false,
                 {},
                 std::move(choices),
                 "",
                 std::move(doc)};
}

// The keys of each section, in the order `barchan params` lists them.
void add_run_and_domain_keys(std::vector<KeySpec>& k) {
  // [run]
  k.push_back(KeySpec{"run",
                      "name",
                      ValueType::string,
                      std::nullopt,
                      true,
                      {},
                      {},
                      "",
                      "scene name, used for the default output directory out/<name>/ "
                      "(default: the scene file's name without .toml)"});
  k.push_back(real_key("run", "end_time", std::nullopt, positive(), "s",
                       "simulated time at which the run stops"));
  k.push_back(real_key("run", "dt", std::nullopt, Range{0.0, 1.0, false, true}, "s",
                       "time step of the outer loop (the fluid step in coupled scenes)"));
  k.push_back(integer_key("run", "max_steps", 0, at_least(0), "",
                          "stop after this many steps even before end_time (0: no limit)"));
  k.push_back(real_key("run", "progress_interval", 10.0, positive(), "s (wall)",
                       "wall time between progress lines when the output is not a terminal"));
  k.push_back(boolean_key("run", "profile", false,
                          "fence at the end of every timed phase, so that summary.json's phase "
                          "split is exact on asynchronous backends (CUDA); off, no phase waits "
                          "for the device"));

  // [domain] -- the paper's half channel by default (docs/physics.md section 1)
  k.push_back(real_key("domain", "lx", 0.4, positive(), "m", "streamwise length Lx"));
  k.push_back(real_key("domain", "ly", 0.025, positive(), "m",
                       "wall-normal height (the half-channel height delta)"));
  k.push_back(real_key("domain", "lz", 0.1, positive(), "m", "spanwise width Lz"));
}

void add_fluid_keys(std::vector<KeySpec>& k) {
  // [fluid]
  k.push_back(enabled_key("fluid"));
  k.push_back(real_key("fluid", "density", 1000.0, positive(), "kg/m^3", "fluid density rho_f"));
  k.push_back(
      real_key("fluid", "viscosity", 1.0e-6, positive(), "m^2/s", "kinematic viscosity nu"));
  k.push_back(path_key("fluid", "initial_field",
                       "stored field (fluid_final.field of an earlier run, relative to the scene "
                       "file) to start from, interpolated when the grid differs; absent: laminar "
                       "profile plus perturbations"));
  // The paper-size wall-resolved grid (docs/physics.md section 3.3): dx+ 31, dz+ 14, first cell y+
  // 0.6.
  k.push_back(integer_key("fluid", "nx", 208, at_least(1), "cells", "cells along x (uniform)"));
  k.push_back(integer_key("fluid", "ny", 48, at_least(2), "cells",
                          "cells along y (stretched towards the no-slip walls)"));
  k.push_back(integer_key("fluid", "nz", 112, at_least(1), "cells", "cells along z (uniform)"));
  k.push_back(
      real_key("fluid", "stretching", 2.5, at_least(0.0), "",
               "tanh stretching gamma of the y grid towards the no-slip walls (0: uniform)"));
  k.push_back(choice_key("fluid", "bottom", "no_slip", {"no_slip", "free_slip"},
                         "bottom boundary (y = 0)"));
  k.push_back(choice_key("fluid", "top", "free_slip", {"free_slip", "no_slip"},
                         "top boundary (y = ly): free_slip for the paper's half channel, no_slip "
                         "for a closed channel"));
  k.push_back(real_key("fluid", "top_velocity", 0.0, Range{-inf, inf, false, false}, "m/s",
                       "streamwise velocity of a no-slip top wall (Couette flow)"));
  k.push_back(
      choice_key("fluid", "subgrid_model", "wale", {"wale", "smagorinsky", "none"},
                 "subgrid viscosity: WALE, Smagorinsky with van Driest damping, or none (DNS)"));
  k.push_back(real_key("fluid", "wale_constant", 0.325, positive(), "", "WALE constant C_w"));
  k.push_back(
      real_key("fluid", "smagorinsky_constant", 0.1, positive(), "", "Smagorinsky constant C_s"));
  k.push_back(real_key("fluid", "van_driest_a_plus", 26.0, positive(), "",
                       "van Driest damping length A+ of the Smagorinsky model"));
  k.push_back(choice_key("fluid", "forcing", "flow_rate",
                         {"flow_rate", "pressure_gradient", "none"},
                         "what drives the mean flow: a fixed bulk velocity, a fixed mean pressure "
                         "gradient, or nothing"));
  k.push_back(real_key("fluid", "bulk_velocity", 0.28, positive(), "m/s",
                       "bulk velocity U_b held by flow_rate forcing (Re_b = 14000 in the paper); "
                       "also the laminar start's bulk velocity"));
  k.push_back(real_key("fluid", "pressure_gradient", 10.24, positive(), "Pa/m",
                       "-dP/dx of pressure_gradient forcing (rho u*^2 / delta for Re_tau = 400)"));
  k.push_back(
      real_key("fluid", "cfl", 0.5, Range{0.0, 3.0, false, true}, "",
               "CFL number of the adaptive step, dt max(abs(u)/dx + abs(v)/dy + abs(w)/dz); above "
               "1.5 only with allow_large_cfl"));
  k.push_back(boolean_key("fluid", "allow_large_cfl", false,
                          "run even when fluid.cfl exceeds 1.5 (stability studies; linear theory "
                          "gives sqrt(3) for advection along one axis)"));
  k.push_back(real_key("fluid", "diffusion_number", 0.5, Range{0.0, 0.6, false, true}, "",
                       "viscous limit of the step, dt nu_eff sum(1/dx^2) over the explicit axes"));
  k.push_back(boolean_key("fluid", "implicit_diffusion", true,
                          "wall-normal diffusion implicit (Crank-Nicolson), so the near-wall cells "
                          "do not limit dt"));
  k.push_back(integer_key("fluid", "divergence_every", 10, at_least(0), "steps",
                          "steps between divergence checks (0: never)"));
  k.push_back(real_key("fluid", "divergence_limit", 1e-8, positive(), "",
                       "the run stops when dt max|div u| exceeds this after a projection"));
  k.push_back(integer_key("fluid", "z_ranks", 0, at_least(0), "ranks",
                          "on several ranks, how many the grid is cut across along z (it must "
                          "divide them); 0 chooses: x slabs while they reach, then pencils with "
                          "the fewest z parts"));
  k.push_back(real_key("fluid", "perturbation", 0.2, at_least(0.0), "",
                       "amplitude of the laminar start's perturbations relative to bulk_velocity"));
  k.push_back(
      integer_key("fluid", "seed", 1, at_least(0), "", "seed of the laminar start's noise"));
  k.push_back(real_key("fluid", "laminar_floor", 0.0, at_least(0.0), "m",
                       "height of the laminar start's bottom wall (the top of a bed; the fluid "
                       "below it starts at rest)"));
  k.push_back(real_key("fluid", "statistics_from", 0.0, at_least(0.0), "s",
                       "simulated time from which plane-and-time averages accumulate"));
  k.push_back(integer_key("fluid", "statistics_every", 10, at_least(1), "steps",
                          "steps between statistics samples"));
}

void add_grains_keys(std::vector<KeySpec>& k) {
  // [grains]
  k.push_back(enabled_key("grains"));
  k.push_back(
      real_key("grains", "density", 2500.0, positive(), "kg/m^3", "grain density rho_p (glass)"));
  k.push_back(real_key("grains", "diameter_mean", 0.2e-3, positive(), "m",
                       "mean of the Gaussian grain-diameter distribution"));
  k.push_back(real_key("grains", "diameter_sd", 0.025e-3, at_least(0.0), "m",
                       "standard deviation of the grain-diameter distribution"));
  k.push_back(real_key("grains", "diameter_min", 0.15e-3, positive(), "m",
                       "smallest diameter (the Gaussian is truncated here)"));
  k.push_back(real_key("grains", "diameter_max", 0.25e-3, positive(), "m",
                       "largest diameter (the Gaussian is truncated here)"));
  k.push_back(path_key("grains", "initial_state",
                       "grains to start from: a grains_final.csv of an earlier run (relative to "
                       "the scene file); inserted grains are added to them"));
  k.push_back(real_key("grains", "young_modulus", 5e6, positive(), "Pa", "Young's modulus E"));
  k.push_back(real_key("grains", "poisson_ratio", 0.45, Range{0.0, 0.5, true, false}, "",
                       "Poisson ratio nu"));
  k.push_back(real_key("grains", "restitution", 0.1, Range{0.01, 1.0, true, true}, "",
                       "normal restitution coefficient e (grain-grain and grain-wall)"));
  k.push_back(real_key("grains", "friction", 0.6, at_least(0.0), "", "sliding friction mu"));
  k.push_back(real_key("grains", "rolling_friction", 0.0, at_least(0.0), "",
                       "rolling friction mu_r (used by rolling_model epsd2 and cdt)"));
  k.push_back(choice_key("grains", "rolling_model", "none", {"none", "epsd2", "cdt"},
                         "rolling resistance: none, EPSD2 spring, or CDT constant torque"));
  k.push_back(real_key("grains", "dt_fraction", 0.2, Range{0.0, 1.0, false, true}, "",
                       "DEM step as a fraction of the Rayleigh time of the smallest grain "
                       "(rounded down so that run.dt holds a whole number of DEM steps)"));
  k.push_back(KeySpec{"grains",
                      "allow_large_dt",
                      ValueType::boolean,
                      SceneValue{false},
                      false,
                      {},
                      {},
                      "",
                      "run even when the DEM step exceeds 0.3 Rayleigh times"});
  k.push_back(real_key("grains", "skin", 5e-5, positive(), "m", "Verlet-list skin"));
  k.push_back(choice_key("grains", "neighbour_list", "auto", {"auto", "half", "full"},
                         "Verlet list: half (each pair once, partner's force added atomically), "
                         "full (each pair from both sides, no atomics); auto: half on CPU "
                         "backends, full on GPUs"));
  k.push_back(choice_key("grains", "history_precision", "double", {"double", "float"},
                         "storage of the grain-grain contacts' tangential and rolling springs: "
                         "float halves their memory traffic, the arithmetic stays double (wall "
                         "contacts keep double); its cost in accuracy: docs/benchmarks.md"));
  k.push_back(boolean_key("grains", "sleep", false,
                          "put grains at rest to sleep: held in place, no contact evaluation "
                          "among them, woken by a changed force (docs/numerics.md, \"Sleeping "
                          "grains\")"));
  k.push_back(
      real_key("grains", "sleep_speed", 1e-4, positive(), "m/s",
               "a grain is quiet while its speed and its rim speed (omega r) stay below this"));
  k.push_back(real_key("grains", "sleep_time", 1e-3, positive(), "s",
                       "quiet this long in a row before a grain falls asleep"));
  k.push_back(real_key("grains", "wake_force", 0.5, Range{0.0, 1.0, true, true}, "",
                       "a sleeper wakes when a contact's force changes by more than this "
                       "fraction of its frozen value plus this fraction of the sleeper's weight, "
                       "or its fluid force by more than this fraction of its weight"));
  k.push_back(real_key("grains", "overlap_limit", 0.05, Range{0.0, 1.0, false, true}, "",
                       "stop when an overlap exceeds this fraction of the smaller diameter"));
  k.push_back(real_key("grains", "gravity", 9.81, at_least(0.0), "m/s^2",
                       "gravitational acceleration, along -y"));
  for (const char* axis : {"x", "y", "z"})
    k.push_back(choice_key("grains", std::string("boundary_") + axis,
                           axis[0] == 'x' ? "open" : (axis[0] == 'y' ? "wall" : "periodic"),
                           {"periodic", "wall", "open"},
                           std::string("grains at the ends of the domain along ") + axis +
                               ": periodic, wall (planes at 0 and L), open (leaving grains are "
                               "removed and counted)"));
  k.push_back(KeySpec{"grains",
                      "top_wall",
                      ValueType::boolean,
                      SceneValue{false},
                      false,
                      {},
                      {},
                      "",
                      "with boundary_y = wall: also a wall at y = ly (the paper has none)"});
  k.push_back(choice_key("grains", "still_water", "none", {"none", "di_felice", "schiller_naumann"},
                         "settle in water at rest (one-way, no fluid solver): buoyancy and the "
                         "drag of this law on every grain; none: grains in vacuum"));
  k.push_back(real_key("grains", "water_density", 1000.0, positive(), "kg/m^3",
                       "density of the still water"));
  k.push_back(real_key("grains", "water_viscosity", 1.0e-6, positive(), "m^2/s",
                       "kinematic viscosity of the still water"));
  k.push_back(real_key("grains", "settled_speed", 0.0, at_least(0.0), "m/s",
                       "end the run early once every grain has stayed slower than this for "
                       "settled_window (0: never; for building piles)"));
  k.push_back(real_key("grains", "settled_window", 0.01, positive(), "s",
                       "how long the grains must stay below settled_speed"));
  k.push_back(integer_key("grains", "seed", 1, at_least(0), "",
                          "random seed of the diameters and positions (same seed, same grains; "
                          "[[insert]] table i draws from seed + i)"));
}

void add_insert_keys(std::vector<KeySpec>& k) {
  // [[insert]] -- one table per region; grains of table i get origin tag t0 + i - 1, t0 one above
  // the largest tag of grains.initial_state (0 without one)
  KeySpec count = integer_key("insert", "count", 0, at_least(1), "",
                              "grains to insert without overlaps into this region");
  count.default_value.reset();  // required
  k.push_back(count);
  k.push_back(choice_key("insert", "shape", "box", {"box", "cylinder", "cone"},
                         "region; cylinder and cone stand on y = base_y with their axis along y"));
  for (const char* axis : {"x", "y", "z"}) {
    k.push_back(real_key("insert", std::string("lo_") + axis, 0.0, {}, "m",
                         std::string("box: lower ") + axis));
    k.push_back(real_key("insert", std::string("hi_") + axis, 0.0, {}, "m",
                         std::string("box: upper ") + axis));
  }
  k.push_back(real_key("insert", "center_x", 0.0, {}, "m", "cylinder/cone axis: x"));
  k.push_back(real_key("insert", "center_z", 0.0, {}, "m", "cylinder/cone axis: z"));
  k.push_back(real_key("insert", "base_y", 0.0, {}, "m", "cylinder/cone base: y"));
  k.push_back(
      real_key("insert", "radius", 0.0, at_least(0.0), "m", "cylinder/cone radius (at the base)"));
  k.push_back(real_key("insert", "height", 0.0, at_least(0.0), "m", "cylinder/cone height"));
  k.push_back(real_key("insert", "velocity_y", 0.0, {}, "m/s",
                       "initial y velocity of the inserted grains"));
  k.push_back(KeySpec{"insert",
                      "fixed",
                      ValueType::boolean,
                      SceneValue{false},
                      false,
                      {},
                      {},
                      "",
                      "the grains never move (a rough base or an obstacle); they still touch "
                      "the others"});
}

void add_coupling_keys(std::vector<KeySpec>& k) {
  // [coupling]
  k.push_back(enabled_key("coupling"));
  k.push_back(
      choice_key("coupling", "formulation", "paper", {"paper", "volume_averaged"},
                 "paper: div u = 0 with a momentum source; volume_averaged: CFDEM model A, the "
                 "fluid volume fraction in mass and momentum (two-way only; one-way the fluid "
                 "never sees the grains and both are the same)"));
  k.push_back(choice_key("coupling", "drag", "di_felice", {"di_felice", "schiller_naumann"},
                         "drag law on each grain"));
  k.push_back(boolean_key("coupling", "voidage", true,
                          "Di Felice's voidage function eps^(2 - chi) with the projected fluid "
                          "volume fraction (false: the single-grain law; Schiller-Naumann is a "
                          "single-grain law and ignores it)"));
  k.push_back(boolean_key("coupling", "pressure_force", true,
                          "pressure-gradient force -V grad P on each grain (the mean driving "
                          "gradient included)"));
  k.push_back(
      boolean_key("coupling", "viscous_force", true, "viscous force V div tau on each grain"));
  k.push_back(boolean_key("coupling", "virtual_mass", true,
                          "virtual mass C_vm rho_f V (Du_f/Dt - dv/dt), integrated implicitly"));
  k.push_back(real_key("coupling", "added_mass_coefficient", 0.5, at_least(0.0), "",
                       "C_vm of the virtual mass"));
  k.push_back(boolean_key("coupling", "buoyancy", true, "buoyancy -rho_f V g on each grain"));
  k.push_back(boolean_key("coupling", "two_way", true,
                          "the fluid receives the grains' reaction (false: one-way coupling, the "
                          "grains feel the fluid only)"));
  k.push_back(boolean_key("coupling", "implicit_drag", false,
                          "the fluid's drag reaction semi-implicit, -beta (u^{n+1} - v_p): no "
                          "step limit from dense beds, at the price of an exchange exact only up "
                          "to -beta (u^{n+1} - u^n) per step (false: explicit, exact)"));
  k.push_back(real_key("coupling", "drag_number", 0.5, Range{0.0, 4.0, false, true}, "",
                       "explicit drag: the fluid step's cap, dt times the fluid's largest drag "
                       "rate phi beta / (rho_f V) over 1 - c, c = C_vm phi the virtual mass's "
                       "share (both over eps volume-averaged); the lagged exchange is stable "
                       "below 2; above 0.5 only with allow_large_drag_number"));
  k.push_back(boolean_key("coupling", "allow_large_drag_number", false,
                          "run even when coupling.drag_number exceeds 0.5 (stability studies)"));
  k.push_back(real_key("coupling", "filter_half_width", 2.0, positive(), "grain diameters",
                       "half width of the grain-to-grid filter (a cosine bell integrated over "
                       "each cell)"));

  k.push_back(real_key("coupling", "pressure_tolerance", 1e-10, Range{0, 1e-3, false, true}, "",
                       "volume_averaged: relative residual at which the variable-coefficient "
                       "pressure solve stops"));
  k.push_back(integer_key("coupling", "pressure_max_iterations", 200, at_least(1), "",
                          "volume_averaged: most iterations of the pressure solve; the run stops "
                          "with an error when they do not reach pressure_tolerance"));
}

void add_dunes_keys(std::vector<KeySpec>& k) {
  // [dunes]
  k.push_back(enabled_key("dunes"));
  k.push_back(real_key("dunes", "every", 0.5, positive(), "s",
                       "simulated time between two rows of dunes.csv (also at the start and the "
                       "end)"));
  k.push_back(real_key("dunes", "cell", 2.0, positive(), "grain diameters",
                       "edge of the square cells of the top-view height map (mean diameter of "
                       "the free grains)"));
  k.push_back(real_key("dunes", "min_height", 1.5, positive(), "grain diameters",
                       "a cell is part of a dune where its highest grain top stands this high "
                       "above the floor (1.5: more than one layer of grains)"));
  k.push_back(integer_key("dunes", "min_grains", 100, at_least(1), "",
                          "a connected patch of dune cells with fewer grains is not a dune"));
  k.push_back(real_key("dunes", "celerity_window", 0.0, at_least(0.0), "s",
                       "a dune's celerity is the least-squares slope of its C_x over the rows of "
                       "the last this many seconds (0: every row since the first)"));
}

void add_motion_keys(std::vector<KeySpec>& k) {
  // [motion] (docs/analyses.md, "Moving grains and exchange")
  k.push_back(enabled_key("motion"));
  k.push_back(real_key("motion", "threshold", 0.1, positive(), "friction velocities",
                       "a grain moves while its speed exceeds this many friction velocities "
                       "(Lima et al. 2024: 0.1)"));
  k.push_back(real_key("motion", "friction_velocity", 0.0, at_least(0.0), "m/s",
                       "the friction velocity u* the threshold counts in (0: the fluid's bottom-"
                       "wall friction velocity at the start of the run)"));
  k.push_back(real_key("motion", "speed", 0.0, at_least(0.0), "m/s",
                       "the threshold speed itself, instead of threshold x u* (0: not used)"));
  k.push_back(real_key("motion", "debounce", 0.0, at_least(0.0), "s",
                       "a motion ends at the first sample below the threshold only when the "
                       "samples of the next this many seconds stay below it (0: at once)"));
  k.push_back(real_key("motion", "track_every", 0.0, at_least(0.0), "s",
                       "write the paths of exchanged grains to tracks.csv, a point every this many "
                       "seconds while they move (0: no tracks)"));
  k.push_back(integer_key("motion", "track_points", 200, Range{2, 1000000, true, true}, "",
                          "the most points a track keeps; a longer trip keeps every second point, "
                          "then every fourth, ..."));
  k.push_back(integer_key("motion", "track_max", 1000, at_least(1), "tracks",
                          "the most tracks written in a run; later exchanges are counted in "
                          "summary.json but not traced"));
}

void add_window_keys(std::vector<KeySpec>& k) {
  // [windows] and [[window]] (docs/analyses.md, "Window averages")
  k.push_back(enabled_key("windows"));
  k.push_back(real_key("windows", "slice_width", 1.2e-3, positive(), "m",
                       "width of each dune's centreline slice for h(x/L) and q (Lima et al. "
                       "2024: about 1.2 mm); whole map cells, at least one"));
  k.push_back(integer_key("windows", "histogram_bins", 40, Range{1, 10000, true, true}, "",
                          "bins of the histograms of the grains' mean forces, per window"));
  k.push_back(integer_key("windows", "flow_every", 10, at_least(0), "steps",
                          "with a fluid: sample the water's mean velocity and second moments "
                          "around each dune every this many steps of a window (0: not at all)"));
  KeySpec start = real_key("window", "start", 0.0, at_least(0.0), "s", "the window opens");
  start.default_value.reset();  // required
  k.push_back(start);
  KeySpec end = real_key("window", "end", 0.0, at_least(0.0), "s",
                         "the window closes (after start, before the next window's start)");
  end.default_value.reset();
  k.push_back(end);
}

void add_output_keys(std::vector<KeySpec>& k) {
  // [output]
  k.push_back(integer_key("output", "timeseries_every", 1, at_least(1), "steps",
                          "write a row of timeseries.csv every this many steps"));
  k.push_back(real_key("output", "snapshot_every", 0.0, at_least(0.0), "s",
                       "simulated time between HDF5 snapshots of the grains and the fluid in "
                       "DIR/snapshots/ (with grains.xmf and fluid.xmf for ParaView): the first at "
                       "t = 0, the last at the end (0: none)"));
  k.push_back(real_key("output", "checkpoint_every", 3600.0, at_least(0), "s (wall)",
                       "write DIR/checkpoint.bin every this many wall seconds, keeping the one "
                       "before as checkpoint.previous.bin (0: only at the end and on "
                       "SIGINT/SIGTERM, which always write one); `barchan resume` continues it"));
  k.push_back(integer_key("output", "checkpoint_every_steps", 0, at_least(0), "steps",
                          "also write a checkpoint every this many steps (0: none by step count)"));
}

SceneSchema build_schema() {
  SceneSchema s;
  s.sections = {
      {"run", "length and stepping of the run", false, true},
      {"domain", "the computational box (x streamwise, y wall-normal, z spanwise)", false, false},
      {"fluid", "the water: LES of the half channel", true, false},
      {"grains", "the sand: discrete elements with Hertz-Mindlin contacts", true, false},
      {"insert", "an insertion region of [grains]: `count` grains placed without overlap", false,
       false, true},
      {"coupling", "momentum exchange between water and grains", true, false},
      {"dunes",
       "in-situ dune morphology: dunes found from the grains, tracked, written to dunes.csv", true,
       false},
      {"motion",
       "moving grains and the grains exchanged between dunes, sampled every step: exchange.csv "
       "(needs [dunes])",
       true, false},
      {"windows",
       "averages over the [[window]] time windows: m_dot and moving-grain maps, centreline h and "
       "q, force maps and histograms, in DIR/windows/ (needs [motion])",
       true, false},
      {"window", "a time window of [windows]", false, false, true},
      {"output", "what the run writes and how often", false, false},
  };

  add_run_and_domain_keys(s.keys);
  add_fluid_keys(s.keys);
  add_grains_keys(s.keys);
  add_insert_keys(s.keys);
  add_coupling_keys(s.keys);
  add_dunes_keys(s.keys);
  add_motion_keys(s.keys);
  add_window_keys(s.keys);
  add_output_keys(s.keys);
  return s;
}

}  // namespace

bool Range::contains(double x) const {
  if (std::isnan(x)) return false;
  const bool above = min_inclusive ? x >= min : x > min;
  const bool below = max_inclusive ? x <= max : x < max;
  return above && below;
}

std::string Range::describe() const {
  const bool has_min = std::isfinite(min), has_max = std::isfinite(max);
  if (has_min && has_max)
    return fmt::format("{}{:g}, {:g}{}", min_inclusive ? "[" : "(", min, max,
                       max_inclusive ? "]" : ")");
  if (has_min) return fmt::format("{} {:g}", min_inclusive ? ">=" : ">", min);
  if (has_max) return fmt::format("{} {:g}", max_inclusive ? "<=" : "<", max);
  return "any";
}

const SectionSpec* SceneSchema::find_section(const std::string& name) const {
  for (const auto& s : sections)
    if (s.name == name) return &s;
  return nullptr;
}

const KeySpec* SceneSchema::find_key(const std::string& section, const std::string& name) const {
  for (const auto& k : keys)
    if (k.section == section && k.name == name) return &k;
  return nullptr;
}

std::vector<const KeySpec*> SceneSchema::keys_of(const std::string& section) const {
  std::vector<const KeySpec*> out;
  for (const auto& k : keys)
    if (k.section == section) out.push_back(&k);
  return out;
}

const SceneSchema& scene_schema() {
  static const SceneSchema schema = build_schema();
  return schema;
}

std::string type_name(ValueType type) {
  switch (type) {
    case ValueType::boolean:
      return "boolean";
    case ValueType::integer:
      return "integer";
    case ValueType::real_number:
      return "real";
    case ValueType::string:
      return "string";
    case ValueType::choice:
      return "choice";
    case ValueType::path:
      return "path";
  }
  return "?";
}

std::string format_value(const SceneValue& value) {
  struct Formatter {
    std::string operator()(bool b) const { return b ? "true" : "false"; }
    std::string operator()(std::int64_t i) const { return std::to_string(i); }
    std::string operator()(double d) const {
      // shortest form that reads back as the same double, always with a '.' or exponent
      std::string text = fmt::format("{}", d);
      if (text.find_first_of(".eEn") == std::string::npos) text += ".0";
      return text;
    }
    std::string operator()(const std::string& s) const {
      std::string quoted = "\"";
      for (const char c : s) {
        if (c == '"' || c == '\\') quoted += '\\';
        quoted += c;
      }
      return quoted + "\"";
    }
  };
  return std::visit(Formatter{}, value);
}

std::string schema_reference_markdown(const SceneSchema& schema) {
  std::ostringstream out;
  out << "# Scene parameters\n\n"
      << "Every key a scene file (TOML) may hold. Generated by `barchan params`; a key not listed\n"
      << "here is an error. A key without a default is required when its section is present.\n"
      << "Override any key on the command line with `--set section.key=value`.\n";
  for (const auto& section : schema.sections) {
    if (section.repeated)
      out << "\n## [[" << section.name << "]]\n\n"
          << section.doc << ". Repeatable: write one `[[" << section.name
          << "]]` table each; `--set " << section.name << "[i].key=value` sets table i (from 1).";
    else
      out << "\n## [" << section.name << "]\n\n" << section.doc << ".";
    if (section.is_module)
      out << " A module: constructed only when the section is present and `enabled` is true.";
    else if (section.required)
      out << " Required.";
    out << "\n\n| key | type | default | allowed | unit | meaning |\n"
        << "| --- | --- | --- | --- | --- | --- |\n";
    for (const KeySpec* key : schema.keys_of(section.name)) {
      std::string allowed;
      if (key->type == ValueType::choice) {
        for (const auto& c : key->choices) allowed += (allowed.empty() ? "" : ", ") + c;
      } else if (key->type == ValueType::integer || key->type == ValueType::real_number) {
        allowed = key->range.describe();
      } else if (key->type == ValueType::path) {
        allowed = "existing file";
      }
      const std::string def = key->default_value ? format_value(*key->default_value)
                              : key->optional    ? "(none)"
                                                 : "**required**";
      out << "| `" << key->name << "` | " << type_name(key->type) << " | " << def << " | "
          << allowed << " | " << key->unit << " | " << key->doc << " |\n";
    }
  }
  return out.str();
}

}  // namespace barchan
