// Checkpoint and restart at the Simulation level: N steps equal N/2 steps, a checkpoint, a restore
// into a fresh Simulation and N/2 steps, bit for bit (every grain's x, v, omega, force; the
// fluid's u, v, w, p), for a DEM-only, a fluid-only and a coupled scene; and the refusals of a
// checkpoint that cannot apply (torn, corrupt, another build, another scene or grid) and of a
// write that fails.
#include <catch2/catch.hpp>

#include "base/errors.hpp"
#include "core/input/scene.hpp"
#include "core/io/archive.hpp"
#include "core/output/timeseries.hpp"
#include "core/simulation/simulation.hpp"
#include "core/system/build_info.hpp"

#include <sys/resource.h>

#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace barchan;
using Catch::Matchers::Contains;

namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("barchan_test_checkpoint_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// Grains falling onto the floor of a walled box: contacts with the floor and between grains, and
// neighbour rebuilds all along.
const std::string dem_scene =
    "[run]\nend_time = 1.0\ndt = 1e-4\nmax_steps = 24\n"
    "[domain]\nlx = 2e-3\nly = 3e-3\nlz = 2e-3\n"
    "[grains]\nboundary_x = \"wall\"\nboundary_y = \"wall\"\nboundary_z = \"periodic\"\n"
    "[[insert]]\ncount = 150\nhi_x = 2e-3\nhi_y = 1.2e-3\nhi_z = 2e-3\nvelocity_y = -0.2\n";

// A perturbed channel with the WALE model: its step adapts to the CFL limit (the channel statistics
// are an output; tests/cli/test_cli.cpp resumes them).
const std::string fluid_scene =
    "[run]\nend_time = 1.0\ndt = 0.05\nmax_steps = 12\n"
    "[domain]\nlx = 0.04\nly = 0.01\nlz = 0.02\n"
    "[fluid]\nnx = 8\nny = 8\nnz = 8\nperturbation = 0.3\nbulk_velocity = 0.1\n"
    "statistics_every = 2\ndivergence_every = 3\n";

// Grains on the floor of a sheared channel, two-way coupled with the implicit drag and every force.
const std::string coupled_scene =
    "[run]\nend_time = 1.0\ndt = 2e-4\nmax_steps = 8\n"
    "[domain]\nlx = 4e-3\nly = 3e-3\nlz = 2e-3\n"
    "[grains]\nboundary_x = \"periodic\"\nboundary_y = \"wall\"\ntop_wall = false\n"
    "boundary_z = \"periodic\"\n"
    "[[insert]]\ncount = 80\nhi_x = 4e-3\nhi_y = 0.8e-3\nhi_z = 2e-3\n"
    "[fluid]\nnx = 8\nny = 8\nnz = 4\nstretching = 0.0\nbulk_velocity = 0.05\nperturbation = 0.3\n"
    "[coupling]\nimplicit_drag = true\n";

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}
template <class View>
bool same_bits_view(const View& a, const View& b) {
  const auto ha = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), a);
  const auto hb = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), b);
  return ha.span() == hb.span() &&
         std::memcmp(ha.data(), hb.data(), ha.span() * sizeof(typename View::value_type)) == 0;
}

void advance(Simulation& s, long long steps) {
  PhaseTimer timer;
  for (long long k = 0; k < steps && !s.finished(); ++k) s.step(timer);
}

void save(Simulation& s, const fs::path& path) {
  CheckpointWriter out(path.string());
  Archive archive(out);
  s.serialize(archive);
  out.commit();
}

void restore(Simulation& s, CheckpointReader& in) {
  Archive archive(in);
  s.serialize(archive);
}

// The parts of the state in which `a` and `b` differ in any bit (empty: the same state).
std::vector<std::string> differences(const Simulation& a, const Simulation& b) {
  std::vector<std::string> differ;
  const auto compare = [&](bool same, const char* what) {
    if (!same) differ.emplace_back(what);
  };
  const double ta = a.time(), tb = b.time();
  compare(a.steps() == b.steps(), "steps");
  compare(std::memcmp(&ta, &tb, sizeof(double)) == 0, "time");
  compare(TimeseriesOutput::row(a) == TimeseriesOutput::row(b), "timeseries row");
  if (a.dem()) {
    const HostGrains ga = a.dem()->host_grains(), gb = b.dem()->host_grains();
    compare(same_bits(ga.id, gb.id), "grain ids");
    compare(same_bits(ga.x, gb.x), "grain x");
    compare(same_bits(ga.v, gb.v), "grain v");
    compare(same_bits(ga.omega, gb.omega), "grain omega");
    compare(same_bits(ga.force, gb.force), "grain force");
    compare(same_bits(ga.torque, gb.torque), "grain torque");
    compare(a.dem()->rebuilds() == b.dem()->rebuilds(), "neighbour rebuilds");
    compare(a.dem()->sleeping_flags() == b.dem()->sleeping_flags(), "sleeping grains");
  }
  if (a.fluid()) {
    const auto& va = a.fluid()->velocity();
    const auto& vb = b.fluid()->velocity();
    compare(same_bits_view(va.u, vb.u), "fluid u");
    compare(same_bits_view(va.v, vb.v), "fluid v");
    compare(same_bits_view(va.w, vb.w), "fluid w");
    compare(same_bits_view(a.fluid()->pressure(), b.fluid()->pressure()), "fluid p");
  }
  return differ;
}

// Runs `text` for N steps in one go, and for N/2 + checkpoint + restore + N/2, and checks that
// both end in the same bits; `between(at_checkpoint, at_end)` then checks what the second half did.
// A restart can be exact only where two uninterrupted runs are: on parallel backends (OpenMP with
// several threads, CUDA) the grains are binned and their forces summed with atomics, in an order
// that varies from run to run, so there the test says so and compares nothing.
void check_restart_is_exact(
    const std::string& text, const std::string& name, long long n,
    const std::function<void(const Simulation&, const Simulation&)>& between) {
  const Scene scene = Scene::parse(text, name + ".toml", ".");
  Simulation whole(scene), again(scene);
  advance(whole, n);
  advance(again, n);
  REQUIRE(whole.steps() == n);
  if (!differences(whole, again).empty()) {
    WARN("two uninterrupted runs of the " << name << " scene differ on this backend ("
                                          << ExecSpace::name() << "); no restart is bit for bit");
    return;
  }

  const fs::path path = fresh_dir(name) / "checkpoint.bin";
  {
    Simulation first_half(scene);
    advance(first_half, n / 2);
    save(first_half, path);
  }
  Simulation resumed(scene);
  CheckpointReader in(path.string());
  restore(resumed, in);
  in.finish();
  REQUIRE(resumed.steps() == n / 2);
  Simulation at_checkpoint(scene);  // for `between`
  CheckpointReader copy(path.string());
  restore(at_checkpoint, copy);
  advance(resumed, n - n / 2);
  CHECK(differences(whole, resumed) == std::vector<std::string>{});
  between(at_checkpoint, resumed);
}

// A checkpoint of `saved` after 2 steps, restored into `resumed`: refused with `message`.
void check_refused(const std::string& saved, const std::string& resumed, const std::string& name,
                   const std::string& message) {
  Simulation before(Scene::parse(saved, name + "_saved.toml", "."));
  advance(before, 2);
  const fs::path path = fresh_dir(name) / "checkpoint.bin";
  save(before, path);
  Simulation after(Scene::parse(resumed, name + "_resumed.toml", "."));
  CheckpointReader in(path.string());
  CHECK_THROWS_WITH(restore(after, in), Contains(message));
}

}  // namespace

TEST_CASE("a DEM scene restarts bit for bit, through contacts and neighbour rebuilds",
          "[checkpoint]") {
  check_restart_is_exact(dem_scene, "dem", 24,
                         [](const Simulation& at_checkpoint, const Simulation& at_end) {
                           // The second half rebuilt the list and the grains touch: the history and
                           // the list mattered.
                           CHECK(at_end.dem()->rebuilds() > at_checkpoint.dem()->rebuilds());
                           CHECK(at_checkpoint.dem()->max_overlap_ratio() > 0);
                           CHECK(at_end.dem()->max_overlap_ratio() > 0);
                         });
}

TEST_CASE("a perturbed channel restarts bit for bit with its adaptive step", "[checkpoint]") {
  check_restart_is_exact(fluid_scene, "fluid", 12,
                         [](const Simulation& at_checkpoint, const Simulation& at_end) {
                           // The CFL limit, not run.dt, set the steps, and they changed along the
                           // run.
                           const double dt_half = TimeseriesOutput::row(at_checkpoint)[2],
                                        dt_end = TimeseriesOutput::row(at_end)[2];
                           CHECK(dt_half < 0.05);
                           CHECK(dt_end < 0.05);
                           CHECK(dt_half != dt_end);
                         });
}

TEST_CASE("a coupled scene restarts bit for bit", "[checkpoint]") {
  check_restart_is_exact(coupled_scene, "coupled", 8, [](const Simulation&, const Simulation& end) {
    CHECK(end.dem()->max_overlap_ratio() > 0);  // a bed, in contact
  });
}

TEST_CASE("a coupled checkpoint is refused by a coupling that keeps other per-grain state",
          "[checkpoint]") {
  // Without the voidage function the coupling keeps no voidage and drag parts per grain.
  check_refused(coupled_scene, coupled_scene + "voidage = false\n", "coupling_state_refusal",
                "holds 13 coupling values per grain, this scene's coupling keeps 10");
}

TEST_CASE("a volume-averaged coupled scene restarts bit for bit", "[checkpoint]") {
  check_restart_is_exact(coupled_scene + "formulation = \"volume_averaged\"\n", "volume_averaged",
                         8, [](const Simulation& at_checkpoint, const Simulation& end) {
                           CHECK(end.fluid()->pressure_solves().solves >
                                 at_checkpoint.fluid()->pressure_solves().solves);
                         });
}

// The DEM scene with its contact springs stored in float.
std::string with_float_history(const std::string& scene) {
  std::string text = scene;
  const std::string table = "[grains]\n";
  text.insert(text.find(table) + table.size(), "history_precision = \"float\"\n");
  return text;
}

TEST_CASE("a DEM scene with float springs restarts bit for bit; a double checkpoint is refused",
          "[checkpoint]") {
  const std::string text = with_float_history(dem_scene);
  check_restart_is_exact(text, "dem_float", 24,
                         [](const Simulation& at_checkpoint, const Simulation& at_end) {
                           CHECK(at_end.dem()->rebuilds() > at_checkpoint.dem()->rebuilds());
                           CHECK(at_end.dem()->max_overlap_ratio() > 0);
                         });
  check_refused(dem_scene, text, "float_refusal",
                "holds the contact history in double, the scene asks for float "
                "(grains.history_precision)");
}

TEST_CASE("a DEM scene with sleeping grains restarts bit for bit; sleeping on and off do not mix",
          "[checkpoint]") {
  // No gravity: a bed at rest falls asleep within 3 steps, and grains thrown at it wake some.
  const std::string text =
      "[run]\nend_time = 1.0\ndt = 1e-4\nmax_steps = 24\n"
      "[domain]\nlx = 2e-3\nly = 3e-3\nlz = 2e-3\n"
      "[grains]\nboundary_x = \"wall\"\nboundary_y = \"wall\"\nboundary_z = \"periodic\"\n"
      "gravity = 0.0\nsleep = true\nsleep_speed = 1e-3\nsleep_time = 3e-4\n"
      "[[insert]]\ncount = 120\nhi_x = 2e-3\nhi_y = 1.2e-3\nhi_z = 2e-3\n"
      "[[insert]]\ncount = 30\nlo_y = 1.3e-3\nhi_x = 2e-3\nhi_y = 1.8e-3\nhi_z = 2e-3\n"
      "velocity_y = -0.2\n";
  check_restart_is_exact(
      text, "dem_sleep", 24, [](const Simulation& at_checkpoint, const Simulation& at_end) {
        CHECK(at_checkpoint.dem()->sleeping_grains() > 0);
        CHECK(at_end.dem()->sleeping_flags() != at_checkpoint.dem()->sleeping_flags());
      });
  check_refused(dem_scene, text, "sleep_refusal",
                "was written without sleeping grains, the scene asks for them on (grains.sleep)");
}

TEST_CASE("a torn, corrupt, foreign or mismatched checkpoint is refused with one clear line",
          "[checkpoint]") {
  const Scene scene = Scene::parse(dem_scene, "dem.toml", ".");
  Simulation simulation(scene);
  advance(simulation, 2);
  const fs::path dir = fresh_dir("refusals");
  const fs::path good = dir / "checkpoint.bin";
  save(simulation, good);
  std::string bytes;
  {
    std::ifstream in(good, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    bytes = s.str();
  }
  const auto refusal = [&](const std::string& content) {
    const fs::path bad = dir / "bad.bin";
    std::ofstream(bad, std::ios::binary) << content;
    try {
      CheckpointReader in(bad.string());
      Simulation other(scene);
      restore(other, in);
      in.finish();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  CHECK(refusal(bytes) == "accepted");
  CHECK_THAT(refusal(bytes.substr(0, bytes.size() / 2)), Contains("truncated or torn"));
  CHECK_THAT(refusal(bytes.substr(0, 10)), Contains("not a barchan checkpoint"));
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10;
  CHECK_THAT(refusal(flipped), Contains("is corrupt (its payload checksum does not match)"));
  std::string magic = bytes;
  magic[0] = 'X';
  CHECK_THAT(refusal(magic), Contains("wrong magic"));
  std::string version = bytes;
  version[8] = 99;
  CHECK_THAT(refusal(version), Contains("has format version 99"));
  // Another build: the same checkpoint with a different git hash in its header.
  const std::string identity = checkpoint_build_identity();
  const std::size_t at = bytes.find(identity);
  REQUIRE(at == 16);
  std::string foreign = bytes;
  const std::size_t git = identity.find("(git ") + 5;
  foreign[at + git] = foreign[at + git] == '0' ? '1' : '0';
  CHECK_THAT(refusal(foreign), Contains("was written by another build") &&
                                   Contains("resumes bit for bit only on the build that wrote it"));

  // Another scene: the DEM checkpoint into a fluid Simulation, and a fluid one on another grid.
  {
    Simulation fluid(Scene::parse(fluid_scene, "fluid.toml", "."));
    CheckpointReader in(good.string());
    CHECK_THROWS_WITH(restore(fluid, in), Contains("holds the modules 'grains', this scene builds "
                                                   "'fluid'"));
  }
  {
    Simulation fluid(Scene::parse(fluid_scene, "fluid.toml", "."));
    save(fluid, dir / "fluid.bin");
    Simulation finer(Scene::parse(fluid_scene, "fluid.toml", ".", {"fluid.nx=10"}));
    CheckpointReader in((dir / "fluid.bin").string());
    CHECK_THROWS_WITH(restore(finer, in), Contains("holds 'fluid.velocity.u' of 10 x 10 x 10, this "
                                                   "scene has 12 x 10 x 10 (a different grid"));
  }
}

TEST_CASE("a checkpoint that cannot be written is a RunError and leaves the previous one whole",
          "[checkpoint]") {
  const Scene scene = Scene::parse(fluid_scene, "fluid.toml", ".");
  Simulation simulation(scene);
  const fs::path dir = fresh_dir("unwritable");
  CHECK_THROWS_WITH(save(simulation, dir / "missing" / "checkpoint.bin"),
                    Contains("cannot create '") && Contains("checkpoint.bin.tmp'"));

  // A full disk, as the file-size limit makes it: the write fails, the earlier file stays.
  const fs::path path = dir / "checkpoint.bin";
  save(simulation, path);
  const auto size = fs::file_size(path);
  rlimit old{};
  getrlimit(RLIMIT_FSIZE, &old);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = old;
  small.rlim_cur = size / 2;
  setrlimit(RLIMIT_FSIZE, &small);
  std::string message;
  try {
    save(simulation, path);
  } catch (const RunError& e) {
    message = e.what();
  }
  setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);
  CHECK_THAT(message, Contains("cannot write '") && Contains("checkpoint.bin.tmp'"));
  CHECK_FALSE(fs::exists(dir / "checkpoint.bin.tmp"));
  CHECK(fs::file_size(path) == size);
  CheckpointReader in(path.string());  // still whole
  Simulation again(scene);
  restore(again, in);
  in.finish();
}

TEST_CASE("a View comes back with its saved extents and bits, reallocated where they differ",
          "[checkpoint]") {
  const fs::path path = fresh_dir("views") / "views.bin";
  Kokkos::View<double** [3], MemSpace> springs("springs", 5, 4);
  Kokkos::View<std::int64_t*, MemSpace> ids("ids", 7);
  const auto host = Kokkos::create_mirror_view(springs);
  for (int i = 0; i < 5; ++i)
    for (int s = 0; s < 4; ++s)
      for (int c = 0; c < 3; ++c) host(i, s, c) = 1.0 / (1 + i + 10 * s + 100 * c);
  Kokkos::deep_copy(springs, host);
  Kokkos::deep_copy(ids, -3);
  {
    CheckpointWriter out(path.string());
    out.view("springs", springs);
    out.view("ids", ids);
    out.value("count", 42);
    out.commit();
  }
  CheckpointReader in(path.string());
  Kokkos::View<double** [3], MemSpace> restored("restored", 2, 9);  // another shape
  in.view("springs", restored);
  CHECK(restored.extent(0) == 5);
  CHECK(restored.extent(1) == 4);
  CHECK(restored.label() == "restored");
  CHECK(same_bits_view(restored, springs));
  Kokkos::View<std::int64_t*, MemSpace> grid_ids("grid_ids", 8);
  CHECK_THROWS_WITH(in.view("ids", grid_ids, true),
                    Contains("holds 'ids' of 7, this scene has 8 (a different grid or scene)"));
  CheckpointReader again(path.string());
  CHECK_THROWS_WITH(again.value<int>("springs"),
                    Contains("holds 'springs' as 5 x 4 x 3 of 8-byte values, expected rank 0"));
}

TEST_CASE("a checkpoint record holding a non-finite number is refused, naming it and the element",
          "[checkpoint]") {
  const fs::path path = fresh_dir("non_finite") / "state.bin";
  Kokkos::View<double* [3], MemSpace> x("x", 4);
  const auto host = Kokkos::create_mirror_view(x);
  Kokkos::deep_copy(host, 1.0);
  host(2, 1) = std::numeric_limits<double>::quiet_NaN();
  Kokkos::deep_copy(x, host);
  {
    CheckpointWriter out(path.string());
    out.value("time", std::numeric_limits<double>::infinity());
    out.values("radii", std::vector<float>{1e-4f, -std::numeric_limits<float>::infinity()});
    out.view("x", x);
    out.commit();
  }
  CheckpointReader in(path.string());  // checksum and trailer whole: the damage is in the numbers
  CHECK_THROWS_WITH(in.value<double>("time"),
                    Contains("checkpoint '" + path.string() + "'") &&
                        Contains("holds a non-finite value inf in 'time' at element 0"));
  CHECK_THROWS_WITH(in.values<float>("radii"),
                    Contains("holds a non-finite value -inf in 'radii' at element 1"));
  CHECK_THROWS_WITH(in.view("x", x), Contains("holds a non-finite value nan in 'x' at element 7"));
}
