// The run directory rules: results are never overwritten by accident, atomic writes (text and
// HDF5) leave either the old or the new file, and write failures are errors, not silent losses;
// an HDF5 file every MPI rank writes its part of (ctest runs that at 1 to 4 ranks) holds every
// part, read back through HDF5's own API, and a failure is an error on every rank.
#include <catch2/catch.hpp>

#include "base/errors.hpp"
#include "core/io/hdf5_file.hpp"
#include "core/io/output_files.hpp"
#include "core/system/parallel.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>

#if defined(BARCHAN_HAVE_HDF5)
#include <hdf5.h>
#endif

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

#if defined(BARCHAN_HAVE_HDF5)
namespace {
// A dataset's values and shape, read through HDF5's own API.
std::pair<std::vector<double>, std::vector<hsize_t>> read_dataset(const std::string& path,
                                                                  const char* name) {
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  REQUIRE(file >= 0);
  const hid_t set = H5Dopen2(file, name, H5P_DEFAULT);
  REQUIRE(set >= 0);
  const hid_t space = H5Dget_space(set);
  std::vector<hsize_t> dims(H5Sget_simple_extent_ndims(space));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  std::size_t n = 1;
  for (const hsize_t d : dims) n *= d;
  std::vector<double> values(n);
  CHECK(H5Dread(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) >= 0);
  H5Sclose(space);
  H5Dclose(set);
  H5Fclose(file);
  return {values, dims};
}
}  // namespace
#endif

TEST_CASE("an HDF5 file every rank writes holds every rank's part, and fails on every rank",
          "[decomposition]") {
  if (!hdf5_available()) return;  // the one-rank case above checks the refusal
#if defined(BARCHAN_HAVE_HDF5)
  const int ranks = barchan::parallel::size(), me = barchan::parallel::rank();
  const fs::path dir =
      fs::temp_directory_path() / ("barchan_test_hdf5_parts_" + std::to_string(ranks));
  if (barchan::parallel::is_root()) {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  barchan::parallel::barrier();
  for (const bool through_rank_0 : {false, true}) {
    INFO("through rank 0: " << through_rank_0);
    const std::string path = (dir / (through_rank_0 ? "gathered.h5" : "parallel.h5")).string();
    {
      Hdf5File file = Hdf5File::every_rank(path, through_rank_0);
      file.attribute("time", 0.25);
      file.write("nodes", std::vector<double>{0, 1, 2}, {3}, "m", "rank 0's values");
      // Rows: rank r holds rows 2r and 2r + 1 of a (2 ranks) x 3 table, value 10 row + column.
      std::vector<double> rows;
      for (int row = 2 * me; row < 2 * me + 2; ++row)
        for (int column = 0; column < 3; ++column) rows.push_back(10 * row + column);
      file.write_part("rows", rows, {2 * static_cast<std::size_t>(ranks), 3},
                      {2 * static_cast<std::size_t>(me), 0}, {2, 3}, "", "two rows a rank");
      // Blocks of a [z][y][x] = 2 x 2 x (2 ranks) array: rank r holds x = 2r .. 2r + 1 of the
      // lower z plane and, on rank 0 only, the whole upper one (no part on the other ranks).
      std::vector<double> block;
      for (int y = 0; y < 2; ++y)
        for (int x = 2 * me; x < 2 * me + 2; ++x) block.push_back(100 * 0 + 10 * y + x);
      const std::size_t nx = 2 * static_cast<std::size_t>(ranks);
      file.write_part("lower", block, {1, 2, nx}, {0, 0, 2 * static_cast<std::size_t>(me)},
                      {1, 2, 2}, "", "a block a rank");
      std::vector<double> upper;
      if (me == 0)
        for (int y = 0; y < 2; ++y)
          for (std::size_t x = 0; x < nx; ++x) upper.push_back(100 + 10 * y + x);
      const std::size_t mine = me == 0 ? 1 : 0;
      file.write_part("upper", upper, {1, 2, nx}, {0, 0, 0}, {mine, mine * 2, mine * nx}, "",
                      "rank 0's alone");
      CHECK_THROWS_AS(file.write_part("wrong", std::vector<double>{1}, {2}, {0}, {2}, "", ""),
                      std::logic_error);  // a part that does not fill its box (each rank alone)
      file.commit();
    }
    barchan::parallel::barrier();
    const auto [rows, row_shape] = read_dataset(path, "rows");
    CHECK(row_shape == std::vector<hsize_t>{2 * static_cast<hsize_t>(ranks), 3});
    int wrong = 0;
    for (std::size_t n = 0; n < rows.size(); ++n) wrong += rows[n] != 10 * (n / 3) + n % 3;
    CHECK(wrong == 0);
    const auto [lower, lower_shape] = read_dataset(path, "lower");
    const auto [upper, upper_shape] = read_dataset(path, "upper");
    const std::size_t nx = 2 * static_cast<std::size_t>(ranks);
    wrong = 0;
    for (std::size_t y = 0; y < 2; ++y)
      for (std::size_t x = 0; x < nx; ++x) {
        wrong += lower[y * nx + x] != 10.0 * y + x;
        wrong += upper[y * nx + x] != 100 + 10.0 * y + x;
      }
    CHECK(wrong == 0);
    CHECK(read_dataset(path, "nodes").first == std::vector<double>{0, 1, 2});
    CHECK_FALSE(fs::exists(path + ".tmp"));
    // A directory that is not there: every rank's commit is the same error, and nothing is left.
    const std::string lost = (dir / "missing" / "lost.h5").string();
    try {
      Hdf5File file = Hdf5File::every_rank(lost, through_rank_0);
      file.write_part("rows", std::vector<double>{1.0 * me}, {static_cast<std::size_t>(ranks)},
                      {static_cast<std::size_t>(me)}, {1}, "", "");
      file.commit();
      FAIL("a file in a missing directory was committed");
    } catch (const RunError& e) {
      CHECK_THAT(e.what(),
                 Catch::Contains("missing/lost.h5") || Catch::Contains("failed on another rank"));
    }
    barchan::parallel::barrier();
    CHECK_FALSE(fs::exists(dir / "missing"));
  }
  barchan::parallel::barrier();
  if (barchan::parallel::is_root()) fs::remove_all(dir);
#endif
}
