// Scene -> DEM settings and grains; the grain state file (see grain_scene.hpp).
#include "core/input/grain_scene.hpp"

#include "base/errors.hpp"
#include "core/dem/grain_insertion.hpp"
#include "core/io/output_files.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace barchan {

namespace {

GrainBoundary boundary_of(const std::string& name) {
  if (name == "periodic") return GrainBoundary::periodic;
  if (name == "wall") return GrainBoundary::wall;
  return GrainBoundary::open;
}

GrainMaterial material_of(const Scene& scene) {
  return {scene.real("grains.young_modulus"), scene.real("grains.poisson_ratio"),
          scene.real("grains.density")};
}

double smallest_radius(const Scene& scene, const HostGrains& grains) {
  double r = 0.5 * scene.real("grains.diameter_min");
  for (const double g : grains.radius) r = std::min(r, g);
  return r;
}

const char* state_header = "id,tag,x,y,z,vx,vy,vz,wx,wy,wz,radius,fixed";
constexpr const char* state_columns[] = {"id", "tag", "x",  "y",  "z",      "vx",   "vy",
                                         "vz", "wx",  "wy", "wz", "radius", "fixed"};

// Table i of [[insert]] as an insertion request (diameters and seed from [grains]).
InsertionRequest insertion_of(const Scene& scene, int table, int tag) {
  const std::string t = Scene::instance("insert", table) + ".";
  const auto real = [&](const char* key) { return scene.real(t + key); };
  InsertionRequest request;
  request.count = scene.integer(t + "count");
  request.diameters = {scene.real("grains.diameter_mean"), scene.real("grains.diameter_sd"),
                       scene.real("grains.diameter_min"), scene.real("grains.diameter_max")};
  auto& region = request.region;
  const std::string& shape = scene.text(t + "shape");
  region.shape = shape == "cone"       ? InsertionRegion::Shape::cone
                 : shape == "cylinder" ? InsertionRegion::Shape::cylinder
                                       : InsertionRegion::Shape::box;
  region.lo = {real("lo_x"), real("lo_y"), real("lo_z")};
  region.hi = {real("hi_x"), real("hi_y"), real("hi_z")};
  region.center_x = real("center_x");
  region.center_z = real("center_z");
  region.base_y = real("base_y");
  region.radius = real("radius");
  region.height = real("height");
  const bool empty = region.shape == InsertionRegion::Shape::box
                         ? !(region.hi[0] > region.lo[0] && region.hi[1] > region.lo[1] &&
                             region.hi[2] > region.lo[2])
                         : !(region.radius > 0 && region.height > 0);
  if (empty)
    throw InputError(fmt::format("{}: [[insert]] table {}: the {} region is empty (set its {})",
                                 scene.origin(t + "count"), table, shape,
                                 region.shape == InsertionRegion::Shape::box
                                     ? "lo_x..hi_z with lo < hi"
                                     : "radius and height"));
  request.velocity = {0, real("velocity_y"), 0};
  request.fixed = scene.boolean(t + "fixed");
  request.seed = static_cast<std::uint64_t>(scene.integer("grains.seed")) + table;
  request.tag = tag;
  return request;
}

}  // namespace

int dem_substeps(const Scene& scene, const HostGrains& grains) {
  const double t_r = rayleigh_time(smallest_radius(scene, grains), material_of(scene));
  const double wanted = scene.real("grains.dt_fraction") * t_r;
  return static_cast<int>(std::ceil(scene.real("run.dt") / wanted - 1e-9));
}

DemSettings dem_settings_from_scene(const Scene& scene, const HostGrains& grains) {
  DemSettings s;
  s.material = material_of(scene);
  s.restitution = scene.real("grains.restitution");
  s.friction = scene.real("grains.friction");
  s.rolling_friction = scene.real("grains.rolling_friction");
  const std::string& rolling = scene.text("grains.rolling_model");
  s.rolling = rolling == "epsd2" ? kernels::dem::RollingResistance::epsd2
              : rolling == "cdt" ? kernels::dem::RollingResistance::cdt
                                 : kernels::dem::RollingResistance::none;
  s.dt = scene.real("run.dt") / dem_substeps(scene, grains);
  s.allow_large_dt = scene.boolean("grains.allow_large_dt");
  s.skin = scene.real("grains.skin");
  const std::string& list = scene.text("grains.neighbour_list");
  s.list_kind = list == "half"   ? NeighbourListKind::half
                : list == "full" ? NeighbourListKind::full
                                 : NeighbourListKind::automatic;
  s.float_history = scene.text("grains.history_precision") == "float";
  s.sleep.enabled = scene.boolean("grains.sleep");
  s.sleep.quiet_speed = scene.real("grains.sleep_speed");
  s.sleep.quiet_time = scene.real("grains.sleep_time");
  s.sleep.wake_force = scene.real("grains.wake_force");
  s.overlap_limit = scene.real("grains.overlap_limit");
  s.gravity = {0, -scene.real("grains.gravity"), 0};
  s.box_lo = {0, 0, 0};
  s.box_hi = {scene.real("domain.lx"), scene.real("domain.ly"), scene.real("domain.lz")};
  s.boundary = {boundary_of(scene.text("grains.boundary_x")),
                boundary_of(scene.text("grains.boundary_y")),
                boundary_of(scene.text("grains.boundary_z"))};
  s.top_wall = scene.boolean("grains.top_wall");
  const std::string& water = scene.text("grains.still_water");
  s.still_water = water == "di_felice"          ? StillWaterDrag::di_felice
                  : water == "schiller_naumann" ? StillWaterDrag::schiller_naumann
                                                : StillWaterDrag::none;
  s.water = {scene.real("grains.water_density"), scene.real("grains.water_viscosity")};
  return s;
}

HostGrains initial_grains_from_scene(const Scene& scene) {
  HostGrains grains;
  if (const auto file = scene.path("grains.initial_state")) grains = read_grain_state(*file);
  const int first_tag =
      grains.tag.empty() ? 0 : 1 + *std::max_element(grains.tag.begin(), grains.tag.end());
  for (int table = 1; table <= scene.instances("insert"); ++table) {
    const InsertionRequest request = insertion_of(scene, table, first_tag + table - 1);
    try {
      insert_grains(grains, request);
    } catch (const InputError& e) {
      throw InputError(fmt::format("{}: [[insert]] table {}: {}",
                                   scene.origin(Scene::instance("insert", table)), table,
                                   e.what()));
    }
  }
  if (grains.size() == 0)
    throw InputError(
        fmt::format("{}: [grains] is enabled but has no grains: add an [[insert]] table or set "
                    "grains.initial_state",
                    scene.origin("grains")));
  return grains;
}

void write_grain_state(const std::string& path, const HostGrains& g) {
  std::ostringstream out;
  out << state_header << '\n';
  for (std::size_t i = 0; i < g.size(); ++i) {
    out << g.id[i] << ',' << g.tag[i];
    for (const auto* v : {&g.x[i], &g.v[i], &g.omega[i]})
      for (const double c : *v) out << ',' << fmt::format("{}", c);
    out << ',' << fmt::format("{}", g.radius[i]) << ',' << int(g.fixed[i]) << '\n';
  }
  write_file_atomically(path, out.str());
}

HostGrains read_grain_state(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(fmt::format("{}: cannot read the grain state file", path));
  std::string line;
  std::getline(in, line);
  if (line != state_header)
    throw InputError(fmt::format("{}:1: not a barchan grain state file (expected the header '{}')",
                                 path, state_header));
  HostGrains g;
  int number = 1;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty()) continue;
    std::istringstream fields(line);
    std::string field;
    std::vector<double> values;
    while (std::getline(fields, field, ',')) {
      // strtod, not stod: a subnormal value (a velocity decayed to 1e-316) is a number, which
      // strtod returns exactly while flagging ERANGE; only an overflow is refused.
      errno = 0;
      char* end = nullptr;
      const double value = std::strtod(field.c_str(), &end);
      if (field.empty() || end != field.c_str() + field.size() ||
          (errno == ERANGE && std::abs(value) > 1))
        throw InputError(fmt::format("{}:{}: '{}' is not a number", path, number, field));
      values.push_back(value);
    }
    if (values.size() != 13)
      throw InputError(fmt::format("{}:{}: expected 13 values ({}), got {}", path, number,
                                   state_header, values.size()));
    const auto refuse = [&](std::size_t column, const char* what) {
      throw InputError(fmt::format("{}:{}: {} {} (got {})", path, number, state_columns[column],
                                   what, values[column]));
    };
    for (std::size_t c = 0; c < values.size(); ++c)
      if (!std::isfinite(values[c])) refuse(c, "is not a finite number");
    for (const std::size_t c : {std::size_t(0), std::size_t(1)})  // id and tag
      if (values[c] != std::floor(values[c]) || values[c] < 0 || values[c] > 9.0e15)
        refuse(c, "must be a non-negative integer");
    if (values[12] != 0 && values[12] != 1) refuse(12, "must be 0 or 1");
    if (!(values[11] > 0)) refuse(11, "must be positive");
    g.x.push_back({values[2], values[3], values[4]});
    g.v.push_back({values[5], values[6], values[7]});
    g.omega.push_back({values[8], values[9], values[10]});
    g.force.push_back({0, 0, 0});
    g.torque.push_back({0, 0, 0});
    g.radius.push_back(values[11]);
    g.id.push_back(static_cast<std::int64_t>(values[0]));
    g.next_id = std::max(g.next_id, g.id.back() + 1);
    g.tag.push_back(static_cast<int>(values[1]));
    g.fixed.push_back(values[12] != 0 ? 1 : 0);
  }
  return g;
}

}  // namespace barchan
