// The driver as a user meets it: exit codes, one-line errors naming file:line and the key, nothing
// written on bad input, refuse-to-overwrite, --set, `info`, `params`, checkpoints and `resume`,
// the benchmark's JSON line, and the HDF5/XDMF snapshots as an independent reader
// (tests/cli/check_snapshots.py) sees them.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <sys/wait.h>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

namespace fs = std::filesystem;
using Catch::Matchers::Contains;

namespace {

struct Result {
  int exit_code;
  std::string out, err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A scratch directory per test case, under the build tree.
fs::path scratch(const std::string& name) {
  const fs::path dir = fs::path(BARCHAN_TEST_SCRATCH) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

Result run(const std::string& args, const fs::path& cwd) {
  const fs::path out = cwd / ".stdout", err = cwd / ".stderr";
  const std::string command = "cd '" + cwd.string() + "' && " + args + " >'" + out.string() +
                              "' 2>'" + err.string() + "' </dev/null";
  const int status = std::system(command.c_str());
  Result r{WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status), slurp(out),
           slurp(err)};
  fs::remove(out);
  fs::remove(err);
  return r;
}

std::string barchan() {
  return std::string("'") + BARCHAN_EXE + "'";
}

void write(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
}

const char* tiny_scene = "[run]\nend_time = 1e-3\ndt = 1e-4\n";

std::size_t count_lines(const std::string& s) {
  std::size_t n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

}  // namespace

TEST_CASE("a misspelt key exits 2 with one line naming file:line and the key, writing nothing",
          "[cli]") {
  const auto dir = scratch("misspelt");
  write(dir / "bad.toml", std::string(tiny_scene) + "[output]\ntimeseries_evry = 3\n");
  const Result r = run(barchan() + " run bad.toml", dir);
  CHECK(r.exit_code == 2);
  CHECK(count_lines(r.err) == 1);
  CHECK_THAT(r.err, Contains("bad.toml:5:"));
  CHECK_THAT(r.err, Contains("unknown key 'output.timeseries_evry'"));
  CHECK_THAT(r.err, Contains("did you mean 'output.timeseries_every'?"));
  CHECK_FALSE(fs::exists(dir / "out"));
}

namespace {

// A scene `text` run in `dir` exits 2 with one line containing `expect`, writing nothing.
void check_refused(const fs::path& dir, const std::string& text, const char* expect) {
  write(dir / "scene.toml", text);
  const Result r = run(barchan() + " run scene.toml", dir);
  INFO(text);
  CHECK(r.exit_code == 2);
  CHECK(count_lines(r.err) == 1);
  CHECK_THAT(r.err, Contains(expect));
  CHECK_FALSE(fs::exists(dir / "out"));
}

}  // namespace

TEST_CASE("every scene error kind exits 2 and writes nothing", "[cli]") {
  const auto dir = scratch("error_kinds");
  struct Case {
    const char* text;
    const char* expect;
  };
  const Case cases[] = {
      {"[run]\nend_time = \"x\"\ndt = 1e-4\n", "scene.toml:2: run.end_time: expected a real"},
      {"[run]\nend_time = 1e-3\ndt = 7\n", "scene.toml:3: run.dt: 7 is out of range"},
      {"[run]\nend_time = 1e-3\n", "scene.toml:1: missing required key 'run.dt'"},
      {"[run]\nend_time = 1e-3\ndt = 1e-4\n[grains]\nenabled = false\ninitial_state = \"no.h5\"\n",
       "scene.toml:6: grains.initial_state: file '"},
      {"[run]\nend_time = 1e-3\ndt = 1e-4 1\n", "scene.toml:3:"},
  };
  for (const auto& c : cases) check_refused(dir, c.text, c.expect);
  const Result missing = run(barchan() + " run nosuch.toml", dir);
  CHECK(missing.exit_code == 2);
  CHECK_THAT(missing.err, Contains("scene file 'nosuch.toml' does not exist"));
}

TEST_CASE("a run writes log.txt, summary.json, timeseries.csv and the resolved scene", "[cli]") {
  const auto dir = scratch("run_ok");
  write(dir / "tiny.toml", tiny_scene);
  const Result r = run(barchan() + " run tiny.toml", dir);
  REQUIRE(r.exit_code == 0);
  const fs::path out = dir / "out" / "tiny";
  const auto summary = nlohmann::json::parse(slurp(out / "summary.json"));
  CHECK(summary["status"] == "ok");
  CHECK(summary["steps"] == 10);
  CHECK(summary["sim_time"].get<double>() == Approx(1e-3).epsilon(1e-12));
  CHECK(summary["wall_s"].get<double>() > 0);
  REQUIRE(summary["phases"].contains("output"));
  CHECK(summary["phases"]["output"]["calls"] == 10);  // a timeseries row per step
  CHECK(summary["results"]["modules"].empty());
  CHECK(fs::exists(out / "log.txt"));
  CHECK(count_lines(slurp(out / "timeseries.csv")) == 11);  // header + 10 steps
  CHECK_THAT(slurp(out / "scene.toml"), Contains("dt = 0.0001"));
}

TEST_CASE("--set overrides a key and is checked, naming the option", "[cli]") {
  const auto dir = scratch("overrides");
  write(dir / "tiny.toml", tiny_scene);
  const Result ok = run(barchan() + " run tiny.toml --out o --set run.dt=5e-4", dir);
  REQUIRE(ok.exit_code == 0);
  CHECK(nlohmann::json::parse(slurp(dir / "o" / "summary.json"))["steps"] == 2);
  const Result bad = run(barchan() + " run tiny.toml --out p --set run.dtt=5e-4", dir);
  CHECK(bad.exit_code == 2);
  CHECK_THAT(bad.err, Contains("--set run.dtt=5e-4: unknown key 'run.dtt'"));
  CHECK_FALSE(fs::exists(dir / "p"));
}

TEST_CASE("a fluid CFL above 1.5 is refused unless allow_large_cfl, naming file:line", "[cli]") {
  const auto dir = scratch("cfl_guard");
  write(dir / "cfl.toml",
        "[run]\nend_time = 1.0\ndt = 0.05\nmax_steps = 6\n"
        "[domain]\nlx = 0.04\nly = 0.01\nlz = 0.02\n"
        "[fluid]\nnx = 8\nny = 8\nnz = 8\nperturbation = 0.3\n"
        "bulk_velocity = 0.1\ncfl = 2.0\n");
  const Result refused = run(barchan() + " run cfl.toml --out o", dir);
  CHECK(refused.exit_code == 2);
  CHECK(count_lines(refused.err) == 1);
  CHECK_THAT(refused.err, Contains("cfl.toml:15: fluid.cfl = 2 is above 1.5") &&
                              Contains("fluid.allow_large_cfl = true runs anyway"));
  CHECK_FALSE(fs::exists(dir / "o"));
  const Result ran = run(barchan() + " run cfl.toml --out o --set fluid.allow_large_cfl=true", dir);
  REQUIRE(ran.exit_code == 0);
  // The steps the CFL number allows: the reported CFL is the one asked for.
  std::ifstream series(dir / "o" / "timeseries.csv");
  std::string header, row, last;
  std::getline(series, header);
  while (std::getline(series, row)) last = row;
  const auto columns = [](const std::string& line) {
    std::vector<std::string> c;
    std::stringstream in(line);
    for (std::string field; std::getline(in, field, ',');) c.push_back(field);
    return c;
  };
  const auto names = columns(header), values = columns(last);
  const auto at = std::find(names.begin(), names.end(), "fluid_cfl") - names.begin();
  REQUIRE(at < static_cast<long>(values.size()));
  CHECK(std::stod(values[at]) == Approx(2.0).epsilon(0.05));
}

// The three non-finite values that issue 17 found accepted by the quickstart; the whole corpus
// (every numeric key of every shipped scene) is tests/input/test_scene.cpp's, in process.
TEST_CASE("a shipped scene given inf or nan exits 2 with one line and writes nothing", "[cli]") {
  const auto dir = scratch("non_finite");
  const std::string scene = std::string(BARCHAN_SOURCE_DIR) + "/cases/quickstart.toml";
  for (const char* option : {"domain.lx=inf", "fluid.density=-inf", "run.end_time=nan"}) {
    const Result r = run(barchan() + " run '" + scene + "' --out o --set " + option, dir);
    INFO(option);
    CHECK(r.exit_code == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK_THAT(r.err,
               Contains(std::string("--set ") + option) && Contains("is not a finite number"));
    CHECK_FALSE(fs::exists(dir / "o"));
  }
}

TEST_CASE("an existing output directory is refused unless --overwrite", "[cli]") {
  const auto dir = scratch("overwrite");
  write(dir / "tiny.toml", tiny_scene);
  REQUIRE(run(barchan() + " run tiny.toml --out o", dir).exit_code == 0);
  const auto first = slurp(dir / "o" / "summary.json");
  const Result refused = run(barchan() + " run tiny.toml --out o", dir);
  CHECK(refused.exit_code == 2);
  CHECK_THAT(refused.err, Contains("exists and is not empty"));
  CHECK(slurp(dir / "o" / "summary.json") == first);
  CHECK(run(barchan() + " run tiny.toml --out o --overwrite", dir).exit_code == 0);

  // A non-empty directory that is not a barchan run is never deleted.
  fs::create_directories(dir / "precious");
  write(dir / "precious" / "thesis.tex", "do not lose");
  const Result kept = run(barchan() + " run tiny.toml --out precious --overwrite", dir);
  CHECK(kept.exit_code == 2);
  CHECK(slurp(dir / "precious" / "thesis.tex") == "do not lose");
}

TEST_CASE("a coupling without grains and water is refused before anything is written", "[cli]") {
  const auto dir = scratch("module");
  write(dir / "coupled.toml", std::string(tiny_scene) + "[coupling]\ndrag = \"di_felice\"\n");
  const Result r = run(barchan() + " run coupled.toml", dir);
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Contains("coupled.toml:4:"));
  CHECK_THAT(r.err, Contains("[coupling] needs both [grains] and [fluid]"));
  CHECK_FALSE(fs::exists(dir / "out"));
}

TEST_CASE(
    "the volume-averaged formulation runs and reports its pressure solves, and a solve that "
    "does not converge stops the run with exit 1",
    "[cli]") {
  const auto dir = scratch("averaged");
  write(dir / "averaged.toml",
        std::string(tiny_scene) +
            "[domain]\nlx = 4e-3\nly = 4e-3\nlz = 4e-3\n"
            "[fluid]\nnx = 8\nny = 8\nnz = 8\n[grains]\n[[insert]]\ncount = 10\n"
            "hi_x = 4e-3\nlo_y = 1e-3\nhi_y = 3e-3\nhi_z = 4e-3\n"
            "[coupling]\nformulation = \"volume_averaged\"\n");
  const Result r = run(barchan() + " run averaged.toml --out ok", dir);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto coupling =
      nlohmann::json::parse(slurp(dir / "ok" / "summary.json"))["results"]["coupling"];
  CHECK(coupling["formulation"] == "volume_averaged");
  CHECK(coupling["worst_momentum_balance_error"].get<double>() < 1e-12);
  const auto& solves = coupling["pressure_solve"];
  CHECK(solves["solves"].get<long long>() >= 3);
  CHECK(solves["mean_iterations"].get<double>() >= 1);
  CHECK(solves["worst_relative_residual"].get<double>() <= 1e-10);

  const Result bad = run(
      barchan() + " run averaged.toml --out failed --set coupling.pressure_max_iterations=1", dir);
  CHECK(bad.exit_code == 1);
  CHECK_THAT(bad.err,
             Contains("weighted pressure solve") && Contains("coupling.pressure_max_iterations"));
  CHECK(count_lines(bad.err) == 1);
}

TEST_CASE("SIGTERM ends a run cleanly with status interrupted", "[cli]") {
  const auto dir = scratch("interrupt");
  // Enough steps to outlast the signal's arrival by far (ended by the signal, not by end_time).
  write(dir / "long.toml",
        "[run]\nend_time = 1e6\ndt = 1e-3\n[output]\ntimeseries_every = 100000\n");
  const Result r =
      run("( " + barchan() + " run long.toml & pid=$!; sleep 1; kill -TERM $pid; wait $pid )", dir);
  CHECK(r.exit_code == 128 + 15);
  const auto summary = nlohmann::json::parse(slurp(dir / "out" / "long" / "summary.json"));
  CHECK(summary["status"] == "interrupted");
  CHECK(summary["steps"].get<long long>() > 0);
  CHECK(summary["sim_time"].get<double>() < 1e6);
}

TEST_CASE("info names the version, Kokkos and its backend, precision, MPI, FFT and HDF5", "[cli]") {
  const auto dir = scratch("info");
  const Result r = run(barchan() + " info --json", dir);
  REQUIRE(r.exit_code == 0);
  const auto info = nlohmann::json::parse(r.out);
  for (const char* key : {"version", "git", "build type", "kokkos", "kokkos backends",
                          "execution space", "precision", "mpi", "fft", "hdf5"})
    CHECK(info.contains(key));
  CHECK_THAT(info["kokkos backends"].get<std::string>(),
             Contains("Serial") || Contains("OpenMP") || Contains("Cuda"));
  CHECK(info["precision"] == "double");
  const Result text = run(barchan() + " info", dir);
  CHECK_THAT(text.out, Contains("execution space:"));
  CHECK(run(barchan() + " --version", dir).out.find("barchan") != std::string::npos);
}

TEST_CASE("params prints the schema, and docs/params.md is that output", "[cli]") {
  const auto dir = scratch("params");
  const Result r = run(barchan() + " params", dir);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Contains("## [run]"));
  CHECK_THAT(r.out, Contains("`end_time`"));
  CHECK(r.out == slurp(fs::path(BARCHAN_SOURCE_DIR) / "docs" / "params.md"));
}

namespace {
// Small scenes whose runs take a fraction of a second: grains falling onto the floor of a box, and
// a perturbed channel on the adaptive step.
const std::string falling_grains =
    "[run]\nend_time = 1.0\ndt = 1e-4\nmax_steps = 20\n"
    "[domain]\nlx = 2e-3\nly = 3e-3\nlz = 2e-3\n"
    "[grains]\nboundary_x = \"wall\"\nboundary_y = \"wall\"\nboundary_z = \"periodic\"\n"
    "[[insert]]\ncount = 60\nhi_x = 2e-3\nhi_y = 1.2e-3\nhi_z = 2e-3\nvelocity_y = -0.2\n";
const std::string small_channel =
    "[run]\nend_time = 1.0\ndt = 0.05\nmax_steps = 20\n"
    "[domain]\nlx = 0.04\nly = 0.01\nlz = 0.02\n"
    "[fluid]\nnx = 8\nny = 8\nnz = 8\nperturbation = 0.3\nbulk_velocity = 0.1\n";

// Checks a resumed run's output against the uninterrupted run's, where a repeat of the
// uninterrupted run gave the same bits. On parallel backends (OpenMP with several threads, CUDA)
// the grains are binned and their forces summed with atomics in an order that varies from run to
// run (see test_checkpoint.cpp), so even a repeat differs; then it warns instead of comparing.
template <class T>
void same_output(const T& resumed, const T& uninterrupted, const T& repeated,
                 const std::string& what) {
  INFO(what);
  if (uninterrupted == repeated)
    CHECK(resumed == uninterrupted);
  else
    WARN(what << ": not compared, two uninterrupted runs differ on this backend");
}

std::vector<std::string> lines_from_step(const std::string& csv, long long first_step) {
  std::vector<std::string> rows;
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);  // the header
  while (std::getline(in, line))
    if (std::stoll(line.substr(0, line.find(','))) >= first_step) rows.push_back(line);
  return rows;
}
}  // namespace

TEST_CASE("the analyses refuse what they cannot do with one line naming the key, writing nothing",
          "[cli]") {
  const auto dir = scratch("analysis_errors");
  struct Case {
    const char* text;
    const char* expect;
  };
  const Case cases[] = {
      {"[motion]\nspeed = 0.01\n", "scene.toml:19: [motion] needs [dunes] enabled"},
      {"[dunes]\n[motion]\n", "[motion] needs a threshold: motion.speed, motion.friction_velocity"},
      {"[dunes]\n[motion]\nspeed = 0.01\n[windows]\n", "[windows] needs at least one [[window]]"},
      {"[dunes]\n[windows]\n[[window]]\nstart = 0\nend = 1\n", "[windows] needs [motion] enabled"},
      {"[dunes]\n[motion]\nspeed = 0.01\n[windows]\n[[window]]\nstart = 0.5\nend = 0.2\n",
       "[[window]] table 1 ends at 0.2 s, not after its start 0.5 s"},
      {"[dunes]\n[motion]\nspeed = 0.01\n[windows]\n[[window]]\nstart = 0\nend = 0.5\n"
       "[[window]]\nstart = 0.4\nend = 0.6\n",
       "[[window]] table 2 starts at 0.4 s, before the window before it ends (0.5 s)"},
  };
  for (const auto& c : cases) check_refused(dir, falling_grains + c.text, c.expect);
}

TEST_CASE("resume continues a run bit for bit: N/2 steps, checkpoint, resume, N/2 steps equal N",
          "[cli]") {
  const auto dir = scratch("resume");
  for (const auto& [name, text, final_file] :
       {std::tuple{"grains", falling_grains, "grains_final.csv"},
        std::tuple{"channel", small_channel, "fluid_final.field"}}) {
    INFO(name);
    // Checkpoints at step 10 and at the end (20): checkpoint.previous.bin is the one of step 10.
    write(dir / (std::string(name) + ".toml"), text + "[output]\ncheckpoint_every_steps = 10\n");
    const std::string whole = std::string(name) + "_whole", half = std::string(name) + "_half",
                      again = std::string(name) + "_again";
    for (const std::string& out : {whole, again})
      REQUIRE(run(barchan() + " run " + name + ".toml --out " + out, dir).exit_code == 0);
    const Result r =
        run(barchan() + " resume " + whole + "/checkpoint.previous.bin --out " + half, dir);
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    same_output(slurp(dir / half / final_file), slurp(dir / whole / final_file),
                slurp(dir / again / final_file), final_file);
    CHECK(slurp(dir / half / "scene.toml") == slurp(dir / whole / "scene.toml"));
    if (std::string(name) == "channel")  // sampled at steps 10 (before the checkpoint) and 20
      same_output(slurp(dir / half / "fluid_statistics.csv"),
                  slurp(dir / whole / "fluid_statistics.csv"),
                  slurp(dir / again / "fluid_statistics.csv"), "fluid_statistics.csv");
    same_output(lines_from_step(slurp(dir / half / "timeseries.csv"), 0),
                lines_from_step(slurp(dir / whole / "timeseries.csv"), 11),
                lines_from_step(slurp(dir / again / "timeseries.csv"), 11), "timeseries rows");
    const auto summary = nlohmann::json::parse(slurp(dir / half / "summary.json"));
    CHECK(summary["status"] == "ok");
    CHECK(summary["steps"] == 20);  // the whole run's
    same_output(summary["sim_time"],
                nlohmann::json::parse(slurp(dir / whole / "summary.json"))["sim_time"],
                nlohmann::json::parse(slurp(dir / again / "summary.json"))["sim_time"], "sim_time");
    CHECK(summary["resumed"]["at_step"] == 10);
    CHECK_THAT(summary["resumed"]["checkpoint"].get<std::string>(),
               Contains(whole + "/checkpoint.previous.bin"));
    CHECK_THAT(slurp(dir / half / "log.txt"), Contains("resumed from "));

    // The finished run is not resumed again, nor continued over in its own directory.
    const Result finished = run(barchan() + " resume " + whole + "/checkpoint.bin", dir);
    CHECK(finished.exit_code == 2);
    CHECK_THAT(finished.err,
               Contains("is of a run that ended at step 20") && Contains("nothing to resume"));
    const Result over = run(barchan() + " resume " + whole + "/checkpoint.previous.bin", dir);
    CHECK(over.exit_code == 2);
    CHECK_THAT(over.err, Contains("holds a finished run (summary.json: status ok)"));
    CHECK(slurp(dir / whole / "summary.json").find("resumed") == std::string::npos);
  }
}

TEST_CASE("SIGTERM writes a checkpoint; resuming it in place ends as the uninterrupted run",
          "[cli]") {
  const auto dir = scratch("resume_sigterm");
  // Long enough to outlast the signal (about a second of stepping on one core); the signal is sent
  // once the time loop has begun (timeseries.csv exists).
  write(dir / "long.toml", falling_grains +
                               "[dunes]\nevery = 1e-3\nmin_grains = 5\nmin_height = 0.6\n"
                               "[motion]\nspeed = 0.02\ndebounce = 2e-3\ntrack_every = 1e-3\n"
                               "[windows]\n[[window]]\nstart = 0.02\nend = 0.12\n"
                               "[[window]]\nstart = 0.15\nend = 0.4\n"
                               "[output]\ntimeseries_every = 10\ncheckpoint_every_steps = 100\n");
  const std::string steps = " --set run.max_steps=3000";
  for (const char* out : {"whole", "again"})
    REQUIRE(run(barchan() + " run long.toml --out " + out + steps, dir).exit_code == 0);
  const Result cut = run("( " + barchan() + " run long.toml --out cut" + steps +
                             " & pid=$!; while [ ! -e cut/timeseries.csv ]; do sleep 0.02; done; "
                             "sleep 0.2; kill -TERM $pid; wait $pid )",
                         dir);
  REQUIRE(cut.exit_code == 128 + 15);
  REQUIRE(fs::exists(dir / "cut" / "checkpoint.bin"));
  const auto interrupted = nlohmann::json::parse(slurp(dir / "cut" / "summary.json"));
  REQUIRE(interrupted["status"] == "interrupted");
  const long long at = interrupted["steps"];
  CHECK(at < 3000);

  // From the checkpoint before the last one where there is one: the rows written after it are
  // cut from timeseries.csv and dunes.csv and computed again.
  const bool earlier = fs::exists(dir / "cut" / "checkpoint.previous.bin");
  const Result r =
      run(barchan() + " resume cut/checkpoint" + (earlier ? ".previous" : "") + ".bin", dir);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto summary = nlohmann::json::parse(slurp(dir / "cut" / "summary.json"));
  CHECK(summary["status"] == "ok");
  CHECK(summary["steps"] == 3000);
  const long long resumed_at = summary["resumed"]["at_step"];
  if (earlier) {
    // Rows (every 10 steps) written after the earlier checkpoint were cut and written again.
    if (at - resumed_at >= 10)
      CHECK_THAT(slurp(dir / "cut" / "log.txt"), Contains("rows after step"));
    CHECK(fs::exists(dir / "cut" / "checkpoint.abandoned.bin"));  // the later one, kept aside
  }
  if (earlier)
    CHECK((resumed_at < at && resumed_at % 100 == 0));
  else
    CHECK(resumed_at == at);
  CHECK(summary["resumed"]["wall_s_total"].get<double>() > summary["wall_s"].get<double>());
  const auto whole = nlohmann::json::parse(slurp(dir / "whole" / "summary.json"));
  // In place: the same timeseries.csv and final state as the run that was never stopped, and one
  // log with both parts.
  for (const char* file : {"grains_final.csv", "timeseries.csv", "dunes.csv", "exchange.csv",
                           "tracks.csv", "windows/profiles.csv", "windows/force_histograms.csv"})
    same_output(slurp(dir / "cut" / file), slurp(dir / "whole" / file), slurp(dir / "again" / file),
                file);
  // The windows: the first complete, the second cut short by the run's end at 0.3 s.
  const auto& windows = summary["results"]["windows"];
  REQUIRE(windows.size() == 2);
  CHECK(windows[0]["complete"] == true);
  CHECK(windows[1]["complete"] == false);
  CHECK(windows[1]["end_s"].get<double>() == Approx(0.3));
  // The settled layer is the dune (min_height 0.6 diameters): its grains' forces are averaged.
  CHECK(windows[1]["dunes"][0]["grains"].get<long long>() > 30);
  CHECK(windows[1]["dunes"][0]["force_x_sd_n"].get<double>() >= 0);
  same_output(
      windows.dump(), whole["results"]["windows"].dump(),
      nlohmann::json::parse(slurp(dir / "again" / "summary.json"))["results"]["windows"].dump(),
      "results.windows");
  for (const char* file : {"windows/window_1.h5", "windows/window_2.h5", "windows/windows.xmf"})
    CHECK(fs::exists(dir / "cut" / file));
  CHECK(count_lines(slurp(dir / "cut" / "dunes.csv")) == 302);  // t = 0, every 1 ms, 0.3 s
  // The grains' motions, kept on the device by id, carried through the checkpoint: the falling
  // grains start to move at once and come to rest in the pile.
  const auto& motions = whole["results"]["exchange"];
  CHECK(motions["motions_started"].get<long long>() >= 60);
  CHECK(motions["motions_ended"].get<long long>() > 0);
  CHECK(summary["results"]["exchange"]["motions_started"] == motions["motions_started"]);
  CHECK(summary["results"]["exchange"]["motions_ended"] == motions["motions_ended"]);
  // One dune: no exchange, so no track, but the open trips went through the checkpoint.
  CHECK(summary["results"]["exchange"]["tracks"] == motions["tracks"]);
  CHECK(motions["tracks"]["written"] == 0);
  const std::string log = slurp(dir / "cut" / "log.txt");
  CHECK_THAT(log, Contains("interrupted by signal 15") && Contains("resumed from") &&
                      Contains("done: 3000 steps"));
}

TEST_CASE("resume refuses a torn or corrupt checkpoint and a bad output directory, writing nothing",
          "[cli]") {
  const auto dir = scratch("resume_refusals");
  write(dir / "grains.toml", falling_grains + "[output]\ncheckpoint_every_steps = 10\n");
  REQUIRE(run(barchan() + " run grains.toml --out first", dir).exit_code == 0);
  const std::string good = slurp(dir / "first" / "checkpoint.previous.bin");
  const auto refused = [&](const std::string& content, const std::string& args) {
    fs::create_directories(dir / "copy");
    std::ofstream(dir / "copy" / "checkpoint.bin", std::ios::binary) << content;
    return run(barchan() + " resume copy/checkpoint.bin " + args, dir);
  };
  std::string flipped = good;
  flipped[good.size() / 3] ^= 1;
  for (const auto& [content, message] :
       {std::pair{good.substr(0, good.size() - 5), "is truncated or torn"},
        std::pair{flipped, "is corrupt (its payload checksum does not match)"},
        std::pair{std::string("not a checkpoint at all"), "is not a barchan checkpoint"}}) {
    const Result r = refused(content, "--out second");
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err,
               Contains("barchan: error: checkpoint 'copy/checkpoint.bin' ") && Contains(message));
    CHECK(count_lines(r.err) == 1);
    CHECK_FALSE(fs::exists(dir / "second"));
  }
  const Result missing = run(barchan() + " resume nowhere.bin", dir);
  CHECK(missing.exit_code == 2);
  CHECK_THAT(missing.err, Contains("checkpoint 'nowhere.bin' cannot be opened"));
  // An output path that cannot be a directory, and one that already holds results.
  write(dir / "a_file", "x");
  const Result not_dir = refused(good, "--out a_file");
  CHECK(not_dir.exit_code == 2);
  CHECK_THAT(not_dir.err, Contains("output path 'a_file' exists and is not a directory"));
  const Result taken = refused(good, "--out first");
  CHECK(taken.exit_code == 2);
  CHECK_THAT(taken.err, Contains("output directory 'first' exists and is not empty"));
  // In place, next to another scene's output.
  write(dir / "copy" / "scene.toml", "# another scene\n");
  const Result foreign = refused(good, "");
  CHECK(foreign.exit_code == 2);
  CHECK_THAT(foreign.err, Contains("holds the output of another scene than checkpoint"));
  CHECK(slurp(dir / "copy" / "scene.toml") == "# another scene\n");
  CHECK_FALSE(fs::exists(dir / "copy" / "log.txt"));
}

TEST_CASE("the stream benchmark prints a JSON line with its bandwidth last", "[cli][bench]") {
  const auto dir = scratch("bench");
  const Result r =
      run(std::string("'") + BARCHAN_BENCH_STREAM + "' --size 100000 --repeats 3", dir);
  REQUIRE(r.exit_code == 0);
  const auto last_line = r.out.substr(r.out.rfind('\n', r.out.size() - 2) + 1);
  const auto result = nlohmann::json::parse(last_line);
  CHECK(result["bench"] == "stream");
  CHECK(result["gb_per_s"].get<double>() > 0);
  CHECK(result["entries"] == 100000);
}

TEST_CASE("a grains scene settles, reports its DEM figures and writes a state that restarts",
          "[cli]") {
  const auto dir = scratch("grains");
  const std::string scene = std::string(BARCHAN_SOURCE_DIR) + "/cases/dem_settle.toml";
  const Result r = run(barchan() + " run '" + scene +
                           "' --out first --set insert[1].count=300 --set run.end_time=2e-3",
                       dir);
  REQUIRE(r.exit_code == 0);
  const auto summary = nlohmann::json::parse(slurp(dir / "first" / "summary.json"));
  CHECK(summary["results"]["grains"]["count"] == 300);
  CHECK(summary["results"]["grains"]["dem_steps"].get<long long>() > 20 * 53 - 1);
  CHECK(summary["particle_steps_per_s"].get<double>() > 0);
  const std::string state = slurp(dir / "first" / "grains_final.csv");
  CHECK(count_lines(state) == 301);
  CHECK_THAT(slurp(dir / "first" / "timeseries.csv"), Contains("grain_kinetic_energy"));

  // The final state starts a second scene (no insertion): same grains. A velocity decayed to a
  // subnormal number (as settled grains' do) must read back.
  const std::size_t second_row = state.find('\n', state.find('\n') + 1) + 1;
  const std::size_t vx_field = [&] {
    std::size_t at = second_row;
    for (int comma = 0; comma < 5; ++comma) at = state.find(',', at) + 1;
    return at;
  }();
  write(dir / "first" / "grains_final.csv",
        state.substr(0, vx_field) + "1.2868391e-316" + state.substr(state.find(',', vx_field)));
  write(dir / "again.toml", std::string("[run]\nend_time = 1e-4\ndt = 1e-4\n[domain]\nlx = 4e-3\n"
                                        "ly = 6e-3\nlz = 4e-3\n[grains]\nboundary_x = \"wall\"\n"
                                        "initial_state = \"first/grains_final.csv\"\n"));
  const Result again = run(barchan() + " run again.toml --out second", dir);
  REQUIRE(again.exit_code == 0);
  CHECK(nlohmann::json::parse(
            slurp(dir / "second" / "summary.json"))["results"]["grains"]["count"] == 300);
}

TEST_CASE(
    "the precursor chain runs: the spin-up's stored field starts the precursor on another grid",
    "[cli]") {
  const auto dir = scratch("precursor");
  const std::string cases = std::string(BARCHAN_SOURCE_DIR) + "/cases/";
  const Result r = run(barchan() + " run '" + cases + "channel_spinup.toml" +
                           "' --out first --set fluid.nx=16 --set fluid.ny=12 --set fluid.nz=8 "
                           "--set run.end_time=0.05 --set fluid.statistics_from=0.02 "
                           "--set fluid.statistics_every=2",
                       dir);
  REQUIRE(r.exit_code == 0);
  const auto summary = nlohmann::json::parse(slurp(dir / "first" / "summary.json"));
  const auto& fluid = summary["results"]["fluid"];
  CHECK(fluid["cells"] == 16 * 12 * 8);
  CHECK(fluid["bulk_velocity_m_s"].get<double>() == Approx(0.28).epsilon(1e-12));
  CHECK(fluid["re_bulk"].get<double>() == Approx(14000).epsilon(1e-9));
  CHECK(fluid["last_divergence"].get<double>() < 1e-12);
  CHECK(summary["cell_steps_per_s"].get<double>() > 0);
  const std::string ts = slurp(dir / "first" / "timeseries.csv");
  CHECK_THAT(ts, Contains("fluid_cfl,bulk_velocity,mean_pressure_gradient"));
  const std::string stats = slurp(dir / "first" / "fluid_statistics.csv");
  CHECK(count_lines(stats) == 2 + 12);
  REQUIRE(fs::file_size(dir / "first" / "fluid_final.field") ==
          16 + 8 * (3 + 4 + 13) + 8 * (16 * 12 * 8 * 2 + 16 * 13 * 8));

  // The precursor on a finer grid starts from it (interpolated and projected).
  const std::string precursor = barchan() + " run '" + cases + "channel_precursor.toml" +
                                "' --set fluid.initial_field=first/fluid_final.field "
                                "--set fluid.nx=24 --set fluid.ny=16 --set fluid.nz=12 "
                                "--set run.end_time=0.02 --set fluid.statistics_from=0";
  const Result later = run(precursor + " --out second", dir);
  REQUIRE(later.exit_code == 0);
  const auto second = nlohmann::json::parse(slurp(dir / "second" / "summary.json"));
  CHECK(second["results"]["fluid"]["cells"] == 24 * 16 * 12);
  CHECK(second["results"]["fluid"]["bulk_velocity_m_s"].get<double>() ==
        Approx(0.28).epsilon(1e-12));

  // A damaged field is an input error naming the file; nothing is written.
  fs::resize_file(dir / "first" / "fluid_final.field", 1000);
  const Result bad = run(precursor + " --out third", dir);
  CHECK(bad.exit_code == 2);
  CHECK_THAT(bad.err, Contains("fluid_final.field: stored fluid field truncated"));
  CHECK_FALSE(fs::exists(dir / "third"));
}

TEST_CASE(
    "a pile in the turbulent channel runs two-way coupled end to end, as single_barchan "
    "starts from the precursor and the settled pile",
    "[cli]") {
  const auto dir = scratch("single_barchan");
  const std::string cases = std::string(BARCHAN_SOURCE_DIR) + "/cases/";
  const std::string grid = " --set fluid.nx=16 --set fluid.ny=12 --set fluid.nz=8";
  // The chain's first link stands in for the precursor (a laminar start, as the spin-up is).
  REQUIRE(run(barchan() + " run '" + cases + "channel_spinup.toml' --out precursor" + grid +
                  " --set run.end_time=0.05",
              dir)
              .exit_code == 0);
  REQUIRE(run(barchan() + " run '" + cases +
                  "pile_single.toml' --out pile --set insert[1].count=300 "
                  "--set insert[1].radius=1.5e-3 --set insert[1].height=3e-3",
              dir)
              .exit_code == 0);
  const std::string coupled = barchan() + " run '" + cases + "single_barchan.toml'" + grid +
                              " --set grains.initial_state=pile/grains_final.csv"
                              " --set fluid.initial_field=precursor/fluid_final.field"
                              " --set run.end_time=3e-3 --set output.timeseries_every=1"
                              " --set output.checkpoint_every_steps=1 --set dunes.every=1e-3"
                              " --set output.snapshot_every=1e-3";
  const Result r = run(coupled + " --out coupled", dir);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto summary = nlohmann::json::parse(slurp(dir / "coupled" / "summary.json"));
  // Resumed from the step before the last, from another working directory: the same final state.
  fs::create_directories(dir / "elsewhere");
  const Result resumed = run(
      barchan() + " resume ../coupled/checkpoint.previous.bin --out ../resumed", dir / "elsewhere");
  INFO(resumed.err);
  REQUIRE(resumed.exit_code == 0);
  REQUIRE(run(coupled + " --out again", dir).exit_code == 0);
  for (const char* file : {"grains_final.csv", "fluid_final.field"})
    same_output(slurp(dir / "resumed" / file), slurp(dir / "coupled" / file),
                slurp(dir / "again" / file), file);
  CHECK(nlohmann::json::parse(slurp(dir / "resumed" / "summary.json"))["steps"] ==
        summary["steps"]);
  // The resumed run's dune rows are the uninterrupted run's last rows; its snapshots carry on the
  // numbering and end on the same last number.
  const std::string resumed_dunes = slurp(dir / "resumed" / "dunes.csv");
  const std::string rows_after = resumed_dunes.substr(resumed_dunes.find('\n') + 1);
  const std::string all_rows = slurp(dir / "coupled" / "dunes.csv");
  CHECK_FALSE(rows_after.empty());
  CHECK(all_rows.size() > rows_after.size());
  CHECK(all_rows.compare(all_rows.size() - rows_after.size(), rows_after.size(), rows_after) == 0);
  auto last_snapshot = [](const fs::path& d) {
    std::string last;
    for (const auto& e : fs::directory_iterator(d / "snapshots"))
      if (e.path().extension() == ".h5") last = std::max(last, e.path().filename().string());
    return last;
  };
  CHECK(last_snapshot(dir / "resumed") == last_snapshot(dir / "coupled"));
  CHECK(fs::exists(dir / "resumed" / "snapshots" / "grains.xmf"));
  const auto& results = summary["results"];
  CHECK(results["modules"] == nlohmann::json::array({"grains", "fluid", "coupling", "dunes"}));
  CHECK(results["grains"]["count"] == 300);
  // dunes.csv: the pile at the start, every 1 ms and at the end.
  const std::string dunes = slurp(dir / "coupled" / "dunes.csv");
  CHECK(count_lines(dunes) >= 5);
  CHECK_THAT(dunes, Contains("\n0,dune,0,") && Contains("\n0.003,dune,0,"));
  CHECK(results["dunes"][0]["grains"].get<long long>() > 100);
  const auto& coupling = results["coupling"];
  CHECK(coupling["worst_momentum_balance_error"].get<double>() < 1e-12);
  CHECK(coupling["fluid_force_on_grains_n"][0].get<double>() > 0);  // the flow drags the pile
  for (const char* part : {"dem", "fluid", "projection", "interpolation"})
    CHECK(coupling["cost_split_s"][part].get<double>() > 0);
  // The fluid forces are applied by the DEM's integration kernel, their time counted there.
  CHECK(coupling["fluid_forces_in_dem_integration"] == true);
  CHECK(coupling["cost_split_s"]["forces"].get<double>() == 0);
  CHECK_THAT(slurp(dir / "coupled" / "timeseries.csv"),
             Contains("bed_averaged_flux_m2_s,fluid_force_on_grains_x"));
}

TEST_CASE("quickstart runs from its settled pile and scripts/plot draws its figures", "[cli]") {
  const auto dir = scratch("quickstart");
  const std::string source = std::string(BARCHAN_SOURCE_DIR);
  REQUIRE(run(barchan() + " run '" + source +
                  "/cases/quickstart_pile.toml' --out pile"
                  " --set insert[1].count=400 --set insert[1].radius=4e-3 --set run.end_time=0.02",
              dir)
              .exit_code == 0);
  const Result r =
      run(barchan() + " run '" + source +
              "/cases/quickstart.toml' --out quick"
              " --set grains.initial_state=pile/grains_final.csv --set run.end_time=0.01"
              " --set dunes.every=0.005",
          dir);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto summary = nlohmann::json::parse(slurp(dir / "quick" / "summary.json"));
  CHECK(summary["results"]["modules"] ==
        nlohmann::json::array({"grains", "fluid", "coupling", "dunes"}));
  CHECK(count_lines(slurp(dir / "quick" / "dunes.csv")) == 4);  // t = 0, 0.005, 0.01
  const Result plot = run(source + "/scripts/plot quick", dir);
  INFO(plot.err);
  REQUIRE(plot.exit_code == 0);
  for (const char* png : {"dune_morphology.png", "top_views.png", "flux.png"})
    CHECK(fs::file_size(dir / "quick" / "plots" / png) > 10000);
  CHECK(run(source + "/scripts/plot nowhere", dir).exit_code == 1);
}

TEST_CASE("grains scenes refuse a missing bed and a DEM step above the guard", "[cli]") {
  const auto dir = scratch("grains_errors");
  write(dir / "empty.toml", std::string(tiny_scene) + "[grains]\nfriction = 0.5\n");
  const Result empty = run(barchan() + " run empty.toml", dir);
  CHECK(empty.exit_code == 2);
  CHECK_THAT(empty.err, Contains("empty.toml:4:") && Contains("has no grains"));
  CHECK_FALSE(fs::exists(dir / "out"));
  const std::string scene = std::string(BARCHAN_SOURCE_DIR) + "/cases/dem_settle.toml";
  const Result fast = run(barchan() + " run '" + scene + "' --set grains.dt_fraction=0.5", dir);
  CHECK(fast.exit_code == 2);
  CHECK_THAT(fast.err, Contains("Rayleigh time"));
  CHECK_FALSE(fs::exists(dir / "out"));
  write(dir / "bad.csv",
        "id,tag,x,y,z,vx,vy,vz,wx,wy,wz,radius,fixed\n0,0,1,2,3,0,0,0,0,0,0,abc,0\n");
  write(dir / "badstate.toml", std::string(tiny_scene) + "[grains]\ninitial_state = \"bad.csv\"\n");
  const Result bad = run(barchan() + " run badstate.toml", dir);
  CHECK(bad.exit_code == 2);
  CHECK_THAT(bad.err, Contains("bad.csv:2: 'abc' is not a number"));
  write(dir / "huge.csv",
        "id,tag,x,y,z,vx,vy,vz,wx,wy,wz,radius,fixed\n0,0,1,2,3,1e999,0,0,0,0,0,1e-4,0\n");
  write(dir / "huge.toml", std::string(tiny_scene) + "[grains]\ninitial_state = \"huge.csv\"\n");
  const Result huge = run(barchan() + " run huge.toml", dir);
  CHECK(huge.exit_code == 2);
  CHECK_THAT(huge.err, Contains("huge.csv:2: '1e999' is not a number"));
  // A damaged state file: every number finite and in range, each refused naming line and column.
  const std::string header = "id,tag,x,y,z,vx,vy,vz,wx,wy,wz,radius,fixed\n";
  const std::string good = "0,0,1e-3,1e-3,1e-3,0,0,0,0,0,0,1e-4,0\n";
  const std::pair<const char*, const char*> damaged[] = {
      {"1,0,1e-3,1e-3,1e-3,nan,0,0,0,0,0,1e-4,0", "damaged.csv:3: vx is not a finite number"},
      {"1,0,1e-3,inf,1e-3,0,0,0,0,0,0,1e-4,0", "damaged.csv:3: y is not a finite number"},
      {"1,0,1e-3,1e-3,1e-3,0,0,0,0,0,-inf,1e-4,0", "damaged.csv:3: wz is not a finite number"},
      {"1.5,0,1e-3,1e-3,1e-3,0,0,0,0,0,0,1e-4,0", "damaged.csv:3: id must be a non-negative"},
      {"1,-2,1e-3,1e-3,1e-3,0,0,0,0,0,0,1e-4,0", "damaged.csv:3: tag must be a non-negative"},
      {"1,0,1e-3,1e-3,1e-3,0,0,0,0,0,0,0,0", "damaged.csv:3: radius must be positive (got 0)"},
      {"1,0,1e-3,1e-3,1e-3,0,0,0,0,0,0,1e-4,2", "damaged.csv:3: fixed must be 0 or 1 (got 2)"},
  };
  write(dir / "damaged.toml",
        std::string(tiny_scene) + "[grains]\ninitial_state = \"damaged.csv\"\n");
  for (const auto& [row, expect] : damaged) {
    write(dir / "damaged.csv", header + good + row + "\n");
    const Result r = run(barchan() + " run damaged.toml", dir);
    INFO(row);
    CHECK(r.exit_code == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK_THAT(r.err, Contains(expect));
    CHECK_FALSE(fs::exists(dir / "out"));
  }
}

// The reduced pile scenes (2 x 2000 grains): each builds two settled piles where its header says,
// writes them, and reports their shapes and the build time.
TEST_CASE("the reduced pile scenes build two settled piles each, placed as stated", "[piles]") {
  const auto dir = scratch("piles");
  struct Expected {
    const char* scene;
    double z_up, z_down;  // pile centres across the span [m]
  };
  for (const Expected& e : {Expected{"piles_aligned_small", 0.05, 0.05},
                            Expected{"piles_offcentred_small", 0.047, 0.053}}) {
    CAPTURE(e.scene);
    const std::string scene = std::string(BARCHAN_SOURCE_DIR) + "/cases/" + e.scene + ".toml";
    const Result r = run(barchan() + " run '" + scene + "' --out " + e.scene, dir);
    REQUIRE(r.exit_code == 0);
    const auto summary = nlohmann::json::parse(slurp(dir / e.scene / "summary.json"));
    const auto& grains = summary["results"]["grains"];
    CHECK(summary["status"] == "ok");
    CHECK_FALSE(grains["settled_at_s"].is_null());  // stopped because the grains came to rest
    CHECK(grains["count"] == 4000);
    CHECK(grains["removed"] == 0);
    CHECK(count_lines(slurp(dir / e.scene / "grains_final.csv")) == 4001);
    const auto& piles = grains["piles"];
    REQUIRE(piles.size() == 2);
    const double x_centre[] = {0.034, 0.050}, z_centre[] = {e.z_up, e.z_down};
    for (int k = 0; k < 2; ++k) {
      CAPTURE(k);
      CHECK(piles[k]["grains"] == 2000);
      CHECK(piles[k]["centroid_x_m"].get<double>() == Approx(x_centre[k]).margin(0.2e-3));
      CHECK(piles[k]["centroid_z_m"].get<double>() == Approx(z_centre[k]).margin(0.2e-3));
      // The paper's piles scaled by 0.27: R ~ 3.9 mm, h ~ 0.8 mm.
      CHECK(piles[k]["radius_m"].get<double>() == Approx(3.9e-3).margin(0.5e-3));
      CHECK(piles[k]["height_m"].get<double>() == Approx(0.8e-3).margin(0.3e-3));
    }
    WARN(e.scene << ": settled at t = " << grains["settled_at_s"] << " s, built in "
                 << summary["wall_s"] << " s wall; piles R = " << piles[0]["radius_m"] << ", "
                 << piles[1]["radius_m"] << " m, h = " << piles[0]["height_m"] << ", "
                 << piles[1]["height_m"] << " m");
  }
}

namespace {

// A small two-way coupled scene: 40 grains settling through a slow flow in a 4 x 4 x 5 mm box on
// an 8 x 6 x 5 grid (no axis the same length, so that a mixed-up axis order cannot pass).
const char* small_coupled_scene =
    "[run]\nend_time = 2e-3\ndt = 1e-4\n[domain]\nlx = 4e-3\nly = 4e-3\nlz = 5e-3\n"
    "[fluid]\nnx = 8\nny = 6\nnz = 5\nbulk_velocity = 0.02\n"
    "[grains]\n[[insert]]\ncount = 40\nhi_x = 4e-3\nlo_y = 1e-3\nhi_y = 3e-3\nhi_z = 5e-3\n"
    "[coupling]\ndrag = \"di_felice\"\n"
    "[output]\ntimeseries_every = 1\nsnapshot_every = 7e-4\n";

bool build_has_hdf5(const fs::path& dir) {
  const Result info = run(barchan() + " info --json", dir);
  REQUIRE(info.exit_code == 0);
  return nlohmann::json::parse(info.out)["hdf5"].get<std::string>().rfind("none", 0) != 0;
}

}  // namespace

TEST_CASE("a drag number above 0.5 is refused unless allow_large_drag_number", "[cli]") {
  const auto dir = scratch("drag_number_guard");
  write(dir / "coupled.toml", small_coupled_scene);
  const std::string command =
      barchan() + " run coupled.toml --out o --set output.snapshot_every=0 --set run.max_steps=1" +
      " --set coupling.drag_number=1";
  const Result refused = run(command, dir);
  CHECK(refused.exit_code == 2);
  CHECK(count_lines(refused.err) == 1);
  CHECK_THAT(refused.err,
             Contains("--set coupling.drag_number=1: coupling.drag_number = 1 is above 0.5") &&
                 Contains("coupling.allow_large_drag_number = true runs anyway"));
  CHECK_FALSE(fs::exists(dir / "o"));
  const Result ran = run(command + " --set coupling.allow_large_drag_number=true", dir);
  CHECK(ran.exit_code == 0);
  CHECK_THAT(slurp(dir / "o" / "summary.json"), Contains("\"drag_number\": 1.0"));
}

TEST_CASE(
    "snapshots of a grains, a fluid and a coupled scene pass an independent h5py and XDMF "
    "check",
    "[snapshots]") {
  const auto dir = scratch("snapshots");
  write(dir / "coupled.toml", small_coupled_scene);
  if (!build_has_hdf5(dir)) {  // a build without HDF5 refuses before writing anything
    const Result refused = run(barchan() + " run coupled.toml --out coupled", dir);
    CHECK(refused.exit_code == 2);
    CHECK(count_lines(refused.err) == 1);
    CHECK_THAT(refused.err, Contains("coupled.toml:24: output.snapshot_every") &&
                                Contains("BARCHAN_ENABLE_HDF5=OFF"));
    CHECK_FALSE(fs::exists(dir / "coupled"));
    return;
  }
  const std::string cases = std::string(BARCHAN_SOURCE_DIR) + "/cases/";
  REQUIRE(run(barchan() + " run '" + cases +
                  "dem_settle.toml' --out grains --set insert[1].count=300 "
                  "--set run.end_time=2e-3 --set output.snapshot_every=5e-4 "
                  "--set output.timeseries_every=1",
              dir)
              .exit_code == 0);
  // 0.015 s is no multiple of the 0.01 s step: snapshots at the first step past each multiple.
  REQUIRE(run(barchan() + " run '" + cases +
                  "channel_spinup.toml' --out fluid --set fluid.nx=16 "
                  "--set fluid.ny=12 --set fluid.nz=8 --set run.end_time=0.05 "
                  "--set output.snapshot_every=0.015 --set output.timeseries_every=1",
              dir)
              .exit_code == 0);
  REQUIRE(run(barchan() + " run coupled.toml --out coupled", dir).exit_code == 0);

  const Result check = run(std::string("'") + BARCHAN_TEST_PYTHON + "' '" + BARCHAN_SOURCE_DIR +
                               "/tests/cli/check_snapshots.py' grains fluid coupled",
                           dir);
  INFO(check.out << check.err);
  CHECK(check.exit_code == 0);
  CHECK_THAT(check.out, Contains("grains: ok: 5 grains snapshots"));
  CHECK_THAT(check.out, Contains("fluid: ok: 4 fluid snapshots at t = [0.0, 0.02, 0.03, 0.05]"));
  CHECK_THAT(check.out, Contains("coupled: ok: 4 grains, 4 fluid snapshots"));
  const auto summary = nlohmann::json::parse(slurp(dir / "coupled" / "summary.json"));
  CHECK(summary["phases"]["snapshots"]["calls"] == 4);
  CHECK_FALSE(fs::exists(dir / "grains" / "snapshots" / "fluid.xmf"));  // only what the scene has
  CHECK_FALSE(fs::exists(dir / "fluid" / "snapshots" / "grains.xmf"));
}

TEST_CASE("a snapshot that cannot be written ends the run with one error line and no partial file",
          "[snapshots]") {
  const auto dir = scratch("snapshots_full");
  if (!build_has_hdf5(dir)) return;  // refused up front: the case above checks it
  // A full disk, as the process sees it: a 40 KiB file-size limit (SIGXFSZ ignored, so writes fail
  // with EFBIG) lets the log, scene and summary through but not the 90 KB fluid snapshot. Open
  // MPI's PMIx keeps its shared-memory store in files, which the limit would break: hash instead.
  const Result r = run("PMIX_MCA_gds=hash bash -c \"trap '' XFSZ; ulimit -f 40; exec " + barchan() +
                           " run '" + BARCHAN_SOURCE_DIR +
                           "/cases/channel_spinup.toml' --out full "
                           "--set fluid.nx=16 --set fluid.ny=12 --set fluid.nz=8 "
                           "--set run.end_time=0.05 --set output.snapshot_every=0.01\"",
                       dir);
  CHECK(r.exit_code == 1);
  CHECK(count_lines(r.err) == 1);
  CHECK_THAT(r.err, Contains("cannot write 'full/snapshots/fluid_000000.h5.tmp': File too large"));
  CHECK(fs::is_empty(dir / "full" / "snapshots"));  // neither the .h5 nor its temporary
  const auto summary = nlohmann::json::parse(slurp(dir / "full" / "summary.json"));
  CHECK(summary["status"] == "error");
  CHECK_THAT(summary["error"].get<std::string>(), Contains("fluid_000000.h5"));
}

// The barchan command on `ranks` MPI ranks (through mpiexec past one).
std::string barchan_on(int ranks) {
  const std::string mpiexec = BARCHAN_MPIEXEC_COMMAND;
  return ranks == 1 ? barchan() : mpiexec + " -n " + std::to_string(ranks) + " " + barchan();
}

TEST_CASE(
    "on several MPI ranks every rank writes its grains and its fluid block into the snapshots, "
    "which pass the independent check",
    "[snapshots]") {
  const std::string mpiexec = BARCHAN_MPIEXEC_COMMAND;
  const auto dir = scratch("snapshots_mpi");
  if (mpiexec.empty() || !build_has_hdf5(dir)) return;  // a single-process build
  write(dir / "coupled.toml", small_coupled_scene);
  const std::string cases = std::string(BARCHAN_SOURCE_DIR) + "/cases/";
  // The grains decomposed on 2 ranks; the coupled scene's fluid in 2 x slabs on 2 ranks and in 2
  // x 2 pencils on 4; a fluid-only channel in 1 x 3 pencils on 3.
  for (const auto& [ranks, out, command] :
       {std::tuple{2, "grains",
                   "run '" + cases +
                       "dem_settle.toml' --set insert[1].count=300 --set run.end_time=1e-3 "
                       "--set output.snapshot_every=5e-4 --set output.timeseries_every=1"},
        std::tuple{2, "coupled_2", std::string("run coupled.toml")},
        std::tuple{4, "coupled_4", std::string("run coupled.toml")},
        std::tuple{3, "fluid_3",
                   "run '" + cases +
                       "channel_spinup.toml' --set fluid.nx=16 --set fluid.ny=12 --set "
                       "fluid.nz=8 --set run.end_time=0.05 --set output.snapshot_every=0.015 "
                       "--set output.timeseries_every=1 --set fluid.z_ranks=3"}}) {
    const Result r = run(barchan_on(ranks) + " " + command + " --out " + out, dir);
    INFO(out << ": " << r.err);
    REQUIRE(r.exit_code == 0);
    CHECK(nlohmann::json::parse(slurp(dir / out / "summary.json"))["ranks"] == ranks);
  }
  CHECK_THAT(slurp(dir / "coupled_4" / "log.txt"), Contains("fluid: 2 x 2 pencils"));
  CHECK_THAT(slurp(dir / "fluid_3" / "log.txt"), Contains("fluid: 1 x 3 pencils"));
  const Result check = run(std::string("'") + BARCHAN_TEST_PYTHON + "' '" + BARCHAN_SOURCE_DIR +
                               "/tests/cli/check_snapshots.py' grains coupled_2 coupled_4 fluid_3",
                           dir);
  INFO(check.out << check.err);
  CHECK(check.exit_code == 0);
  CHECK_THAT(check.out, Contains("grains: ok: 3 grains snapshots"));
  CHECK_THAT(check.out, Contains("coupled_4: ok: 4 grains, 4 fluid snapshots"));
  CHECK_THAT(check.out, Contains("fluid_3: ok: 4 fluid snapshots at t = [0.0, 0.02, 0.03, 0.05]"));
}

namespace {
// grains_final.csv's positions by grain id.
std::map<long long, std::array<double, 3>> final_positions(const std::string& csv) {
  std::map<long long, std::array<double, 3>> at;
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);  // id,tag,x,y,z,...
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string cell;
    std::vector<double> values;
    while (std::getline(fields, cell, ',')) values.push_back(std::stod(cell));
    if (values.size() >= 5)
      at[static_cast<long long>(values[0])] = {values[2], values[3], values[4]};
  }
  return at;
}

// The largest difference between two runs' final positions (the same grains in both).
double largest_difference(const fs::path& a, const fs::path& b) {
  const auto pa = final_positions(slurp(a / "grains_final.csv"));
  const auto pb = final_positions(slurp(b / "grains_final.csv"));
  REQUIRE(pa.size() == pb.size());
  double worst = 0;
  for (const auto& [id, x] : pa)
    for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(x[k] - pb.at(id)[k]));
  return worst;
}
}  // namespace

// The last row's value of a timeseries.csv column.
double last_value(const std::string& csv, const std::string& column) {
  std::istringstream in(csv);
  std::string header, line, last;
  std::getline(in, header);
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  std::istringstream names(header), values(last);
  std::string name, value;
  while (std::getline(names, name, ',') && std::getline(values, value, ','))
    if (name == column) return std::stod(value);
  FAIL("no column " << column);
  return 0;
}

TEST_CASE(
    "a DEM-only and a coupled scene, the grains decomposed on 2 and 3 ranks, end where one rank "
    "does, and their checkpoints resume on any rank count",
    "[cli]") {
  const std::string mpiexec = BARCHAN_MPIEXEC_COMMAND;
  if (mpiexec.empty()) return;  // a build without MPI
  std::string dem_only = falling_grains;
  dem_only.replace(dem_only.find("count = 60"), 10, "count = 200");
  std::string coupled = small_coupled_scene;  // 20 fluid steps, snapshots with the solid fraction
  coupled.replace(coupled.find("count = 40"), 10, "count = 200");
  coupled.replace(coupled.find("[output]\n"), 9, "[output]\ncheckpoint_every_steps = 10\n");
  for (const auto& [name, scene, box] :
       {std::tuple{"ranks", dem_only + "[output]\ncheckpoint_every_steps = 10\n", 2e-3},
        std::tuple{"ranks_coupled", coupled, 4e-3}}) {
    INFO(name);
    const auto dir = scratch(name);
    write(dir / "scene.toml", scene);
    const bool with_fluid = scene.find("[fluid]") != std::string::npos;
    REQUIRE(run(barchan() + " run scene.toml --out one", dir).exit_code == 0);
    const std::string one_series = slurp(dir / "one" / "timeseries.csv");
    for (const int ranks : {2, 3}) {
      const std::string out = "on_" + std::to_string(ranks);
      const Result r = run(barchan_on(ranks) + " run scene.toml --out " + out, dir);
      INFO(r.err);
      REQUIRE(r.exit_code == 0);
      CHECK(largest_difference(dir / "one", dir / out) <= 1e-10 * box);
      const std::string log = slurp(dir / out / "log.txt");
      CHECK_THAT(
          log, Contains("grains: decomposed in space across " + std::to_string(ranks) + " ranks"));
      CHECK_THAT(log, Contains("rank " + std::to_string(ranks - 1) + ": x ["));
      // barchan info says the same of the scene before it runs.
      const Result info = run(barchan_on(ranks) + " info scene.toml", dir);
      CHECK(info.exit_code == 0);
      CHECK_THAT(info.out, Contains("grains: decomposed in space across " + std::to_string(ranks) +
                                    " ranks"));
      CHECK_THAT(info.out, Contains(" grains and "));
      const auto summary = nlohmann::json::parse(slurp(dir / out / "summary.json"));
      CHECK(summary["ranks"] == ranks);
      CHECK(summary["results"]["grains"]["count"] == 200);
      if (!with_fluid) continue;
      // The fluid in x slabs took the grains' sources summed over the ranks.
      CHECK_THAT(log, Contains("fluid: " + std::to_string(ranks) + " x slabs of 8 x 6 x 5 cells"));
      CHECK_THAT(info.out, Contains("fluid: " + std::to_string(ranks) + " x slabs of "));
      CHECK_THAT(info.out, Contains("rank " + std::to_string(ranks - 1) + ": x planes "));
      const std::string series = slurp(dir / out / "timeseries.csv");
      for (const char* column : {"fluid_kinetic_energy", "fluid_force_on_grains_x"}) {
        INFO(column);
        CHECK(last_value(series, column) == Approx(last_value(one_series, column)).epsilon(1e-12));
      }
      CHECK(summary["results"]["coupling"]["worst_momentum_balance_error"].get<double>() <= 1e-12);
    }
    // The 2-rank run's checkpoint of step 10 resumed on 1, 3 and 4 ranks.
    for (const int ranks : {1, 3, 4}) {
      const std::string out = "from_2_on_" + std::to_string(ranks);
      const std::string launch = barchan_on(ranks);
      const Result r = run(launch + " resume on_2/checkpoint.previous.bin --out " + out, dir);
      INFO(r.err);
      REQUIRE(r.exit_code == 0);
      CHECK(nlohmann::json::parse(slurp(dir / out / "summary.json"))["resumed"]["at_step"] == 10);
      CHECK(largest_difference(dir / "one", dir / out) <= 1e-10 * box);
    }
  }
}

// The largest difference between two fluid_final.field files of one grid, over their floating
// values (box, time, face heights, velocities) relative to the largest of them; their header
// (magic line and grid sizes) must be the same.
double largest_field_difference(const fs::path& a, const fs::path& b) {
  const std::string fa = slurp(a), fb = slurp(b);
  constexpr std::size_t header = 16 + 3 * 8;  // "BARCHAN-FLUID-1\n", nx, ny, nz
  REQUIRE(fa.size() == fb.size());
  REQUIRE(fa.size() > header);
  REQUIRE(fa.compare(0, header, fb, 0, header) == 0);
  double worst = 0, largest = 0;
  for (std::size_t at = header; at + 8 <= fa.size(); at += 8) {
    double x, y;
    std::memcpy(&x, fa.data() + at, 8);
    std::memcpy(&y, fb.data() + at, 8);
    worst = std::max(worst, std::abs(x - y));
    largest = std::max(largest, std::abs(x));
  }
  return worst / largest;
}

TEST_CASE(
    "a fluid-only scene in x slabs and in pencils on 2 and 3 ranks ends with the fluid of one rank",
    "[cli]") {
  const std::string mpiexec = BARCHAN_MPIEXEC_COMMAND;
  if (mpiexec.empty()) return;
  const auto dir = scratch("ranks_fluid");
  write(dir / "channel.toml", small_channel + "[output]\ncheckpoint_every_steps = 10\n");
  REQUIRE(run(barchan() + " run channel.toml --out one", dir).exit_code == 0);
  const std::string one_series = slurp(dir / "one" / "timeseries.csv");
  // Slabs, then every rank across z (fluid.z_ranks).
  for (const auto& [ranks, z_ranks] : {std::pair{2, 0}, {3, 0}, {2, 2}, {3, 3}}) {
    const std::string out = "on_" + std::to_string(ranks) + (z_ranks > 0 ? "_pencils" : "");
    const Result r = run(barchan_on(ranks) + " run channel.toml --out " + out +
                             " --set fluid.z_ranks=" + std::to_string(z_ranks),
                         dir);
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    // The blocks' transforms and sums differ from the whole grid's by round-off only.
    CHECK(largest_field_difference(dir / out / "fluid_final.field",
                                   dir / "one" / "fluid_final.field") <= 1e-12);
    const std::string series = slurp(dir / out / "timeseries.csv");
    for (const char* column :
         {"time", "fluid_cfl", "bulk_velocity", "friction_velocity", "fluid_kinetic_energy"}) {
      INFO(column);
      CHECK(last_value(series, column) == Approx(last_value(one_series, column)).epsilon(1e-12));
    }
    // The mean pressure gradient is rho (U_b - bulk before the correction) / dt: a difference of
    // two values of the bulk velocity, so its round-off is that of the bulk, 1e-12 of U_b rho / dt.
    const double dt = last_value(one_series, "dt");
    CHECK(std::abs(last_value(series, "mean_pressure_gradient") -
                   last_value(one_series, "mean_pressure_gradient")) <= 1e-12 * 0.1 * 1000 / dt);
    CHECK(last_value(series, "step") == last_value(one_series, "step"));
    const auto fluid = nlohmann::json::parse(slurp(dir / out / "summary.json"))["results"]["fluid"];
    CHECK(fluid["z_parts"] == std::max(1, z_ranks));
    CHECK(fluid["x_parts"].get<int>() * fluid["z_parts"].get<int>() == ranks);
    CHECK_THAT(
        slurp(dir / out / "log.txt"),
        Contains(z_ranks > 0 ? "fluid: 1 x " + std::to_string(ranks) + " pencils of 8 x 8 x 8 cells"
                             : "fluid: " + std::to_string(ranks) + " x slabs of 8 x 8 x 8 cells"));
  }
  // A cut that does not divide the ranks is refused, naming the key.
  const Result refused =
      run(barchan_on(2) + " run channel.toml --out refused --set fluid.z_ranks=3", dir);
  CHECK(refused.exit_code != 0);
  CHECK_THAT(refused.err, Contains("fluid.z_ranks = 3 does not fit 2 ranks"));
  CHECK(!fs::exists(dir / "refused" / "summary.json"));
  // The 2-rank runs' checkpoints of step 10 resumed on other ranks: the slabs' on 1 and 3, the
  // pencils' (fluid.z_ranks = 2 in its scene) on 1 and on 4, in 2 x 2 pencils.
  for (const auto& [from, ranks] :
       {std::pair{"on_2", 1}, {"on_2", 3}, {"on_2_pencils", 1}, {"on_2_pencils", 4}}) {
    const std::string out = std::string("from_") + from + "_on_" + std::to_string(ranks);
    const Result r =
        run(barchan_on(ranks) + " resume " + from + "/checkpoint.previous.bin --out " + out, dir);
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK(nlohmann::json::parse(slurp(dir / out / "summary.json"))["resumed"]["at_step"] == 10);
    if (ranks == 4)
      CHECK_THAT(slurp(dir / out / "log.txt"), Contains("fluid: 2 x 2 pencils of 8 x 8 x 8 cells"));
    CHECK(largest_field_difference(dir / out / "fluid_final.field",
                                   dir / "one" / "fluid_final.field") <= 1e-12);
  }
}

TEST_CASE("the grain-scale analyses of a scene decomposed on 2 ranks are those of one rank",
          "[cli]") {
  const std::string mpiexec = BARCHAN_MPIEXEC_COMMAND;
  if (mpiexec.empty()) return;
  const auto dir = scratch("ranks_analyses");
  std::string scene = falling_grains;
  scene.replace(scene.find("count = 60"), 10, "count = 200");
  write(dir / "scene.toml", scene +
                                "[dunes]\nevery = 1e-4\nmin_grains = 5\nmin_height = 0.6\n"
                                "[motion]\nspeed = 0.02\ndebounce = 2e-4\ntrack_every = 1e-4\n"
                                "[windows]\n[[window]]\nstart = 0.0005\nend = 0.0015\n");
  REQUIRE(run(barchan() + " run scene.toml --out one", dir).exit_code == 0);
  const Result r = run(barchan_on(2) + " run scene.toml --out two", dir);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(slurp(dir / "two" / "log.txt"), Contains("grains: decomposed in space across 2"));
  CHECK(largest_difference(dir / "one", dir / "two") <= 1e-10 * 2e-3);
  const auto one = nlohmann::json::parse(slurp(dir / "one" / "summary.json"))["results"];
  const auto two = nlohmann::json::parse(slurp(dir / "two" / "summary.json"))["results"];
  // Every grain's motion, sampled from every rank's grains: the same starts, ends and trips.
  CHECK(one["exchange"]["motions_started"].get<long long>() >= 200);
  for (const char* counter : {"motions_started", "motions_ended", "tracks", "pairs"})
    CHECK(two["exchange"][counter] == one["exchange"][counter]);
  REQUIRE(two["exchange"]["piles"].size() == one["exchange"]["piles"].size());
  for (std::size_t p = 0; p < one["exchange"]["piles"].size(); ++p)
    for (const char* measure : {"centroid_x_m", "centroid_z_m", "radius_m"})
      CHECK(two["exchange"]["piles"][p][measure].get<double>() ==
            Approx(one["exchange"]["piles"][p][measure].get<double>()).epsilon(1e-9));
  for (const char* file : {"exchange.csv", "dunes.csv"})
    CHECK(count_lines(slurp(dir / "two" / file)) == count_lines(slurp(dir / "one" / file)));
  // The window's averages over the same grains.
  REQUIRE(two["windows"].size() == 1);
  REQUIRE(one["windows"].size() == 1);
  CHECK(two["windows"][0]["complete"] == true);
  CHECK(two["windows"][0]["dunes"].size() == one["windows"][0]["dunes"].size());
  for (std::size_t d = 0; d < one["windows"][0]["dunes"].size(); ++d) {
    const auto& a = one["windows"][0]["dunes"][d];
    const auto& b = two["windows"][0]["dunes"][d];
    CHECK(b["grains"] == a["grains"]);
    CHECK(b["force_x_sd_n"].get<double>() == Approx(a["force_x_sd_n"].get<double>()).epsilon(1e-8));
  }
}
