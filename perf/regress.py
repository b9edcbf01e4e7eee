#!/usr/bin/python3
"""Performance regression runs (`scripts/bench regress`): a fixed set of benchmarks measured in
callgrind instruction counts (repeatable to a few parts per million on a shared machine) and, in the
full form, in wall time; compared against the baseline committed in perf/baselines/regress.json.

Cases: stream (the triad), dem (a settled bed, the DEM step), fluid (the LES step), coupled (the
scene perf/regress/coupled.toml). `--quick` counts smaller cases and skips the wall times: it is
what scripts/test runs. A figure worse than the baseline by more than the baseline's stated
tolerance fails the run, naming the case, the figure and the change. `--update-baseline` records
this build's figures instead. docs/benchmarks.md ("Regression runs") describes it.

Exit status: 0 when every figure is within tolerance, 1 when one is not, 77 when the baseline was
recorded by another build (instruction counts belong to a compiler and its flags: nothing is
compared), 2 on bad usage.
"""
import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
BASELINE = os.path.join(HERE, "baselines", "regress.json")
COUPLED_SCENE = os.path.join(HERE, "regress", "coupled.toml")
NOT_COMPARED = 77

# The build properties an instruction count depends on (bench JSON "build"; not the git hash), and
# the processor (cpu_model).
IDENTITY_KEYS = ["build type", "compiler", "kokkos", "kokkos backends", "precision", "fft"]

# Sizes per form: counted under callgrind (cg_*) and timed natively (the full form only).
SIZES = {
    "quick": {"stream_entries": 1 << 20, "dem_grains": 2000, "dem_cg_steps": 100,
              "fluid_grid": "32x24x16", "fluid_cg_steps": 5, "coupled_cg_steps": 10},
    "full": {"stream_entries": 1 << 25, "dem_grains": 20000, "dem_cg_steps": 100,
             "dem_steps": 200, "fluid_grid": "64x48x32", "fluid_cg_steps": 3, "fluid_steps": 20,
             "coupled_cg_steps": 20, "coupled_steps": 80},
}
DEFAULT_TOLERANCE = {"instructions": 0.02, "wall_s": 0.75}


def cpu_model():
    """The processor: glibc's string functions and FFTW's codelets are picked for it at run time,
    so the counts belong to it as much as to the compiler."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def fail_usage(message):
    print(f"regress: {message}", file=sys.stderr)
    sys.exit(2)


def run(command, **kwargs):
    result = subprocess.run(command, capture_output=True, text=True, **kwargs)
    if result.returncode != 0:
        sys.stderr.write(result.stderr[-2000:])
        raise SystemExit(f"regress: '{' '.join(command)}' exited {result.returncode}")
    return result


def last_json(text):
    return json.loads(text.strip().splitlines()[-1])


def callgrind(command, function, work):
    """Instructions executed inside `function` (and what it calls), counted by callgrind."""
    out = os.path.join(work, "callgrind.out")
    result = run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                  "--collect-atstart=no", f"--toggle-collect={function}"] + command)
    counted = re.findall(r"Collected : (\d+)", result.stderr)
    os.remove(out)
    if not counted or int(counted[-1]) == 0:
        raise SystemExit(f"regress: callgrind counted nothing in {function} of {command[0]}")
    return int(counted[-1])


def median_wall(command, seconds_of, repeats):
    return statistics.median(seconds_of(run(command)) for _ in range(repeats))


def measure(build, form, repeats, work):
    """Each case's figures: instructions always, wall_s (lower is better) in the full form."""
    size = SIZES[form]
    timed = form == "full"
    binary = lambda name: os.path.join(build, "bin", name)
    cases = {}

    stream = [binary("bench_stream"), "--size", str(size["stream_entries"]), "--repeats", "3"]
    cases["stream"] = {"instructions": callgrind(stream, "barchan::kernels::stream_triad*", work)}
    probe = last_json(run(stream).stdout)
    identity = {k: probe["build"].get(k) for k in IDENTITY_KEYS}
    identity["cpu"] = cpu_model()
    if timed:
        def seconds_per_pass(r):  # from the median bandwidth of 20 passes per repeat
            result = last_json(r.stdout)
            return result["bytes_per_repeat"] / result["gb_per_s"] / 1e9

        cases["stream"]["wall_s"] = median_wall(stream[:3] + ["--repeats", "20"],
                                                seconds_per_pass, repeats)

    # The DEM on a settled bed, written once natively and read back by every run.
    bed = os.path.join(work, f"bed_{size['dem_grains']}.data")
    run([binary("bench_dem"), "--particles", str(size["dem_grains"]), "--steps", "1",
         "--repeats", "1", "--write-bed", bed])
    dem = [binary("bench_dem"), "--bed", bed, "--repeats", "1"]
    cases["dem"] = {"instructions": callgrind(dem + ["--steps", str(size["dem_cg_steps"])],
                                              "barchan::DemEngine::advance*", work)}
    if timed:
        steps = size["dem_steps"]
        cases["dem"]["wall_s"] = median_wall(
            dem + ["--steps", str(steps)],
            lambda r: steps * size["dem_grains"] / last_json(r.stdout)["particle_steps_per_s"],
            repeats)

    fluid = [binary("bench_fluid"), "--grid", size["fluid_grid"], "--repeats", "1"]
    cases["fluid"] = {"instructions": callgrind(
        fluid + ["--steps", str(size["fluid_cg_steps"]), "--warmup", "0"],
        "barchan::FluidSolver::step*", work)}
    if timed:
        steps = size["fluid_steps"]
        cells = 1
        for n in size["fluid_grid"].split("x"):
            cells *= int(n)
        cases["fluid"]["wall_s"] = median_wall(
            fluid + ["--steps", str(steps)],
            lambda r: steps * cells / last_json(r.stdout)["cell_steps_per_s"], repeats)

    out = os.path.join(work, "coupled")
    coupled = lambda steps: [binary("barchan"), "run", COUPLED_SCENE, "--out", out, "--overwrite",
                             "--set", f"run.max_steps={steps}"]
    cases["coupled"] = {"instructions": callgrind(coupled(size["coupled_cg_steps"]),
                                                  "barchan::Simulation::step*", work)}
    if timed:
        def wall_of_run(_):
            with open(os.path.join(out, "summary.json")) as f:
                return json.load(f)["wall_s"]

        cases["coupled"]["wall_s"] = median_wall(coupled(size["coupled_steps"]), wall_of_run,
                                                 repeats)
    return identity, cases


def compare(cases, recorded, tolerance):
    """The failures: one line per figure worse than its baseline by more than the tolerance."""
    failures = []
    for name, figures in cases.items():
        for figure, value in list(figures.items()):
            base = recorded.get(name, {}).get(figure)
            if base is None:
                failures.append(f"{name}: {figure} has no baseline (record one: "
                                f"scripts/bench regress --update-baseline)")
                continue
            change = value / base - 1
            figures[f"{figure}_baseline"] = base
            figures[f"{figure}_change"] = change
            if change > tolerance[figure]:
                failures.append(f"{name}: {figure} {value:.6g} is {100 * change:.2f} % above the "
                                f"baseline {base:.6g} (tolerance {100 * tolerance[figure]:g} %)")
    return failures


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--build", required=True, help="the build directory (its bin/)")
    parser.add_argument("--quick", action="store_true",
                        help="smaller cases, instruction counts only (what scripts/test runs)")
    parser.add_argument("--repeats", type=int, default=5, help="timed repeats (median)")
    parser.add_argument("--baseline", default=BASELINE, help="the baseline file")
    parser.add_argument("--update-baseline", action="store_true",
                        help="record this build's figures as the baseline of this form")
    parser.add_argument("--results-out", help="also write the measured figures here (JSON)")
    parser.add_argument("--results-in",
                        help="compare figures measured earlier (a --results-out file) instead of "
                             "measuring")
    parser.add_argument("--scale-measured", type=float, default=1.0,
                        help="multiply the measured figures by this before comparing (the test "
                             "that a slower build fails)")
    args = parser.parse_args()
    form = "quick" if args.quick else "full"
    if args.repeats < 1:
        fail_usage("--repeats must be at least 1")
    if not args.results_in and shutil.which("valgrind") is None:
        fail_usage("valgrind is not installed (scripts/setup installs it)")

    if args.results_in:
        with open(args.results_in) as f:
            measured = json.load(f)
        form, identity, cases = measured["form"], measured["build"], measured["cases"]
    else:
        with tempfile.TemporaryDirectory(prefix="barchan_regress_") as work:
            identity, cases = measure(args.build, form, args.repeats, work)
    if args.scale_measured != 1.0:
        for figures in cases.values():
            for figure in figures:
                figures[figure] *= args.scale_measured
    if args.results_out:
        os.makedirs(os.path.dirname(os.path.abspath(args.results_out)), exist_ok=True)
        with open(args.results_out, "w") as f:
            json.dump({"form": form, "build": identity, "cases": cases}, f, indent=1)

    baseline = {}
    if os.path.exists(args.baseline):
        with open(args.baseline) as f:
            baseline = json.load(f)
    tolerance = baseline.get("tolerance", DEFAULT_TOLERANCE)
    # One record per build and processor, so that each machine kind compares with its own.
    records = baseline.get(form, [])
    if isinstance(records, dict):
        records = [records]
    if args.update_baseline:
        baseline.setdefault("tolerance", DEFAULT_TOLERANCE)
        baseline[form] = [r for r in records if r["build"] != identity] + [
            {"build": identity, "cases": cases}]
        os.makedirs(os.path.dirname(os.path.abspath(args.baseline)), exist_ok=True)
        tmp = args.baseline + ".partial"
        with open(tmp, "w") as f:
            json.dump(baseline, f, indent=1)
            f.write("\n")
        os.replace(tmp, args.baseline)
        print(f"regress: recorded the {form} baseline in {args.baseline}", file=sys.stderr)
        print(json.dumps({"bench": "regress", "form": form, "updated": True, "cases": cases}))
        return 0

    recorded = next((r for r in records if r["build"] == identity), None)
    result = {"bench": "regress", "form": form, "compared": False, "passed": False,
              "failures": [], "cases": cases}
    if recorded is None:
        why = ("there is no baseline of this form" if not records else
               f"the baselines were recorded by other builds or processors "
               f"({', '.join(str(r['build']) for r in records)}; this is {identity})")
        result["why_not_compared"] = why
        print(f"regress: nothing compared: {why}; scripts/bench regress --update-baseline "
              f"records one", file=sys.stderr)
        print(json.dumps(result))
        return NOT_COMPARED
    failures = compare(cases, recorded["cases"], tolerance)
    for name, figures in cases.items():
        line = ", ".join(f"{k} {v:.6g} ({100 * figures[k + '_change']:+.2f} %)"
                         for k, v in figures.items() if k + "_change" in figures)
        print(f"regress: {name}: {line}", file=sys.stderr)
    for failure in failures:
        print(f"regress: FAILED {failure}", file=sys.stderr)
    result.update(compared=True, passed=not failures, failures=failures)
    print(json.dumps(result))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
