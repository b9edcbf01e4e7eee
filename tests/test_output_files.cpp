// The run directory rules: results are never overwritten by accident, atomic writes leave either
// the old or the new file, and write failures are errors, not silent losses.
#include <catch2/catch.hpp>

#include "core/errors.hpp"
#include "core/output_files.hpp"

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
