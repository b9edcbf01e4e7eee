// The run directory rules: results are never overwritten by accident, atomic writes (text and
// HDF5) leave either the old or the new file, and write failures are errors, not silent losses.
#include <catch2/catch.hpp>

#include "base/errors.hpp"
#include "core/io/hdf5_file.hpp"
#include "core/io/output_files.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;
using namespace barchan;

namespace {
fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("barchan_test_" + name);
  fs::remove_all(dir);
  return dir;
}
std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}
}  // namespace

TEST_CASE("prepare_output_directory creates, refuses and clears only earlier runs", "[files]") {
  const fs::path dir = fresh_dir("prepare");
  prepare_output_directory(dir.string(), false);
  CHECK(fs::is_directory(dir));
  CHECK(fs::is_empty(dir));
  prepare_output_directory(dir.string(), false);  // empty: fine
  std::ofstream(dir / "summary.json") << "{}";
  CHECK_THROWS_AS(prepare_output_directory(dir.string(), false), InputError);
  prepare_output_directory(dir.string(), true);
  CHECK(fs::is_empty(dir));
  std::ofstream(dir / "notes.txt") << "mine";
  CHECK_THROWS_WITH(prepare_output_directory(dir.string(), true),
                    Catch::Contains("holds no earlier barchan run"));
  CHECK(slurp(dir / "notes.txt") == "mine");
  std::ofstream(dir.string() + "_file") << "x";
  CHECK_THROWS_WITH(prepare_output_directory(dir.string() + "_file", false),
                    Catch::Contains("is not a directory"));
  fs::remove(dir.string() + "_file");
  fs::remove_all(dir);
}

TEST_CASE("write_file_atomically replaces whole files and reports failure", "[files]") {
  const fs::path dir = fresh_dir("atomic");
  fs::create_directories(dir);
  write_file_atomically((dir / "a.json").string(), "first");
  write_file_atomically((dir / "a.json").string(), "second");
  CHECK(slurp(dir / "a.json") == "second");
  CHECK_FALSE(fs::exists(dir / "a.json.tmp"));
  CHECK_THROWS_AS(write_file_atomically((dir / "missing" / "a.json").string(), "x"), RunError);
  fs::remove_all(dir);
}

TEST_CASE(
    "an HDF5 file appears whole at commit or not at all, and its failures are one-line "
    "RunErrors",
    "[files]") {
  const fs::path dir = fresh_dir("hdf5");
  fs::create_directories(dir);
  const std::string path = (dir / "a.h5").string();
  if (!hdf5_available()) {
    CHECK_THROWS_WITH(Hdf5File(path), Catch::Contains("BARCHAN_ENABLE_HDF5=OFF"));
    fs::remove_all(dir);
    return;
  }
  {
    Hdf5File file(path);
    file.write("x", std::vector<double>{1, 2, 3, 4, 5, 6}, {2, 3}, "m", "a 2 x 3 array");
    file.attribute("time", 0.5);
    CHECK_THROWS_AS(file.write("y", std::vector<double>{1, 2}, {3}, "m", "too few values"),
                    std::logic_error);
    // A second dataset of the same name: HDF5's own reason, on one line, naming the file.
    try {
      file.write("x", std::vector<std::int64_t>{1}, {1}, "", "a duplicate");
      FAIL("a duplicate dataset was accepted");
    } catch (const RunError& e) {
      const std::string message = e.what();
      CHECK_THAT(message, Catch::Contains("dataset 'x' of '" + path + "' (HDF5: "));
      CHECK(message.find('\n') == std::string::npos);
    }
    CHECK_FALSE(fs::exists(path));  // nothing on disk before commit
    file.commit();
  }
  CHECK(slurp(path).rfind("\x89HDF\r\n\x1a\n", 0) == 0);  // HDF5's signature
  CHECK_FALSE(fs::exists(path + ".tmp"));
  { Hdf5File abandoned((dir / "b.h5").string()); }  // never committed: never written
  CHECK_FALSE(fs::exists(dir / "b.h5"));
  Hdf5File lost((dir / "missing" / "c.h5").string());
  CHECK_THROWS_WITH(lost.commit(), Catch::Contains("missing/c.h5.tmp"));
  fs::remove_all(dir);
}

TEST_CASE("timeseries rows match the header", "[files]") {
  const fs::path dir = fresh_dir("timeseries");
  fs::create_directories(dir);
  {
    TimeSeriesWriter ts;
    ts.open((dir / "t.csv").string(), {"step", "time"});
    ts.row({1, 0.5});
    ts.row({2, 1e-7});
    CHECK_THROWS_AS(ts.row({3}), std::logic_error);
    ts.flush();
  }
  CHECK(slurp(dir / "t.csv") == "step,time\n1,0.5\n2,1e-07\n");
  fs::remove_all(dir);
}

TEST_CASE("AtomicFile appears whole or not at all, and keeps the file it replaces on request",
          "[files]") {
  const fs::path dir = fresh_dir("atomic_file");
  fs::create_directories(dir);
  const std::string path = (dir / "c.bin").string();
  write_file_atomically(path, "old");
  {
    AtomicFile file(path);
    file.write("new", 3);
  }  // not committed: as if the run had crashed while writing
  CHECK(slurp(path) == "old");
  CHECK_FALSE(fs::exists(path + ".tmp"));
  AtomicFile file(path);
  file.write("ne", 2);
  file.write("w", 1);
  file.commit((dir / "c.previous.bin").string());
  CHECK(slurp(path) == "new");
  CHECK(slurp(dir / "c.previous.bin") == "old");
  fs::remove_all(dir);
}

TEST_CASE("a resumed timeseries keeps its rows up to the checkpoint's step and appends after them",
          "[files]") {
  const fs::path dir = fresh_dir("series");
  fs::create_directories(dir);
  const std::string path = (dir / "timeseries.csv").string();
  std::ofstream(path) << "step,time\n1,0.1\n2,0.2\n3,0.3\n4,0.4\n5,0";  // a torn last row
  TimeSeriesWriter series;
  CHECK(series.open_after_step(path, {"step", "time"}, 3) == 2);
  series.row({4, 0.4});
  series.flush();
  CHECK(slurp(path) == "step,time\n1,0.1\n2,0.2\n3,0.3\n4,0.4\n");
  TimeSeriesWriter other;
  CHECK_THROWS_WITH(other.open_after_step(path, {"step", "dt"}, 3),
                    Catch::Contains("has the columns 'step,time', this run writes 'step,dt'"));
  TimeSeriesWriter fresh;
  CHECK(fresh.open_after_step((dir / "none.csv").string(), {"step"}, 3) == 0);
  fresh.flush();
  CHECK(slurp(dir / "none.csv") == "step\n");
  fs::remove_all(dir);
}
