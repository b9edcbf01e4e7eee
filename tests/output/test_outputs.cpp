// The seams every output shares: the Cadence (when an output is due, on simulated time, steps or
// wall time, and across a checkpoint) and the Archive (one serialize() for save and load).
#include <catch2/catch.hpp>

#include "base/errors.hpp"
#include "base/types.hpp"
#include "core/io/archive.hpp"
#include "core/output/cadence.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace barchan;
using Catch::Matchers::Contains;

namespace {

// The steps of a run of `steps` steps of `dt` at which `cadence` comes due (and is passed).
std::vector<long long> due_steps(Cadence cadence, double dt, long long steps) {
  std::vector<long long> due;
  for (long long n = 0; n <= steps; ++n) {
    const RunMoment now{static_cast<double>(n) * dt, n, 0};
    if (cadence.due(now)) {
      due.push_back(n);
      cadence.passed(now);
    }
  }
  return due;
}

// A piece of state as a stateful class describes it.
struct Sample {
  double time = 0;
  std::vector<int> counts;
  std::vector<std::string> names;
  View1D<real> field;
  void serialize(Archive& a) {
    a.value("sample.time", time);
    a.values("sample.counts", counts);
    a.lines("sample.names", names);
    a.view("sample.field", field);
  }
};

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "barchan_test_outputs";
  fs::create_directories(dir);
  return dir / name;
}

}  // namespace

TEST_CASE("a simulated-time cadence is due at t = 0 and at the first step at or past each mark",
          "[outputs]") {
  // every = 0.25 s with dt = 0.1 s: marks 0, 0.25, 0.5, ... fall at steps 0, 3, 5, 8, 10.
  CHECK(due_steps(Cadence::simulated_time(0.25), 0.1, 10) ==
        std::vector<long long>{0, 3, 5, 8, 10});
  // A step that passes several marks writes once, and the grid is kept.
  CHECK(due_steps(Cadence::simulated_time(0.1), 0.25, 4) == std::vector<long long>{0, 1, 2, 3, 4});
  // n * every reached by rounding (0.1 + 0.1 + 0.1 < 0.3) still counts as reaching the mark.
  Cadence c = Cadence::simulated_time(0.3);
  c.passed({0, 0, 0});
  CHECK(c.due({0.1 + 0.1 + 0.1, 3, 0}));
  CHECK(due_steps(Cadence::simulated_time(0), 0.1, 10).empty());  // off
}

TEST_CASE(
    "a step cadence is due at every multiple after step 0; a wall-time one after its interval",
    "[outputs]") {
  CHECK(due_steps(Cadence::steps(3), 0.1, 10) == std::vector<long long>{3, 6, 9});
  CHECK(due_steps(Cadence::steps(0), 0.1, 10).empty());
  Cadence wall = Cadence::wall_time(60);
  CHECK_FALSE(wall.due({0, 1, 59.9}));
  CHECK(wall.due({0, 2, 60.0}));
  wall.passed({0, 2, 61.0});  // counted from when it was written
  CHECK_FALSE(wall.due({0, 3, 120.0}));
  CHECK(wall.due({0, 4, 121.0}));
}

TEST_CASE("a simulated-time cadence keeps its grid across a checkpoint", "[outputs]") {
  Cadence before = Cadence::simulated_time(0.25);
  for (const double t : {0.0, 0.3}) before.passed({t, 0, 0});  // next mark: 0.5
  const fs::path path = scratch("cadence.bin");
  {
    CheckpointWriter out(path.string());
    Archive a(out);
    before.serialize(a, "snapshots");
    out.commit();
  }
  Cadence after = Cadence::simulated_time(0.25);
  CheckpointReader in(path.string());
  Archive a(in);
  after.serialize(a, "snapshots");
  in.finish();
  CHECK_FALSE(after.due({0.45, 0, 0}));
  CHECK(after.due({0.5, 0, 0}));
}

TEST_CASE("one serialize() saves and loads every field, and a mismatch is refused", "[outputs]") {
  Sample saved;
  saved.time = 1.5;
  saved.counts = {3, 1, 4};
  saved.names = {"up", "down", ""};
  saved.field = View1D<real>("sample.field", 5);
  Kokkos::deep_copy(saved.field, real(2.5));
  const fs::path path = scratch("sample.bin");
  {
    CheckpointWriter out(path.string());
    Archive a(out);
    CHECK(a.saving());
    saved.serialize(a);
    out.commit();
  }
  Sample loaded;
  loaded.field = View1D<real>("sample.field", 2);  // another extent: it follows the saved one
  {
    CheckpointReader in(path.string());
    Archive a(in);
    CHECK(a.loading());
    loaded.serialize(a);
    in.finish();
  }
  CHECK(loaded.time == 1.5);
  CHECK(loaded.counts == saved.counts);
  CHECK(loaded.names == saved.names);
  REQUIRE(loaded.field.extent(0) == 5);
  const auto host = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), loaded.field);
  for (int i = 0; i < 5; ++i) CHECK(host(i) == real(2.5));

  // A reader that expects another field, or fewer, names what it found.
  CheckpointReader in(path.string());
  Archive a(in);
  double time = 0;
  a.value("sample.time", time);
  std::vector<int> other;
  CHECK_THROWS_WITH(a.values("sample.other", other),
                    Contains("holds 'sample.counts' where this scene expects 'sample.other'"));
  CheckpointReader short_reader(path.string());
  Archive b(short_reader);
  b.value("sample.time", time);
  CHECK_THROWS_WITH(short_reader.finish(), Contains("holds 'sample.counts' and more"));
}
