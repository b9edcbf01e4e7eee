#!/usr/bin/python3
"""scripts/bench channel: turbulent channel flow against the MKM DNS, run time against error.

Two flows, each on several grids, run with the barchan executable to a statistically steady state:
  closed  the closed channel at Re_tau = 395 (MKM's case) in wall units: delta = 1, u_tau = 1,
          nu = 1/395, box 2 pi x 2 x pi, no-slip walls, fixed mean pressure gradient 1;
  open    the paper's half channel (0.4 x 0.025 x 0.1 m, free-slip top) at Re_b = 14000 with the
          flow-rate forcing (Re_tau about 400 follows).
Each run starts from the laminar profile with perturbations and averages its statistics over the
second half of its time (in eddy turnovers delta / u_tau). A third case:
  paper   the precursor chain of cases/ on the paper's grid: cases/channel_spinup.toml (a coarse grid
          from laminar) and cases/channel_precursor.toml (the paper grid from the spin-up's field),
          with the lengths those scenes give (--turnovers does not apply; --paper-time-scale scales
          them and --paper-set adds overrides, for a smoke test). It is judged also for steadiness: Re_tau against 400, and the drift
          of u_tau (and so of U_b+, the bulk velocity being held) between the two halves of the
          statistics window. U+ and u_rms+ are compared with
Moser, Kim & Mansour (1999) at y+ = 1, 5, 10, 20, 30, 50, 100, 200 (the closed channel folded about
its centre plane); the open channel is compared there too (near-wall and log region). Writes
OUT/channel.json, OUT/channel_cost.png (run time against error), OUT/channel_profiles.png and one
JSON line last.
"""
import argparse
import concurrent.futures
import csv
import json
import math
import os
import subprocess
import sys
import tomllib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import channel_profiles  # noqa: E402


parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--build", required=True, help="barchan build directory (bin/barchan)")
parser.add_argument("--out", required=True, help="output directory")
parser.add_argument("--mkm", help="directory with chan395.means and chan395.reystress")
parser.add_argument("--cases", nargs="+", default=["closed", "open"], choices=["closed", "open", "paper"])
parser.add_argument("--grid", action="append", default=[],
                    help="CASE=NXxNYxNZ (repeatable; default: two grids per case)")
parser.add_argument("--turnovers", type=float, default=30.0,
                    help="run length in eddy turnovers delta/u_tau (statistics over the second half)")
parser.add_argument("--paper-time-scale", type=float, default=1.0,
                    help="paper case: multiply both links' end_time and statistics_from by this (smoke tests)")
parser.add_argument("--paper-set", nargs="+", default=[], metavar="KEY=VALUE",
                    help="paper case: more --set overrides for both links (smoke tests)")
parser.add_argument("--jobs", type=int, default=2, help="runs at once (one core each)")
args = parser.parse_args()

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
PAPER_RE_TAU = 400.0  # the paper's channel (docs/physics.md section 1)
STEADY_RE_TAU_TOLERANCE = 0.02  # issue 18: Re_tau within 2 % of 400
STEADY_DRIFT_TOLERANCE = 0.01  # u_tau's change between the window's halves, relative
DEFAULT_GRIDS = {"closed": ["32x48x32", "48x48x48"], "open": ["64x32x32", "96x40x48"], "paper": ["208x48x112"]}
grids = {c: [] for c in args.cases}
for item in args.grid:
    case, _, grid = item.partition("=")
    if case not in grids or len(grid.split("x")) != 3:
        sys.exit(f"bench channel: --grid wants CASE=NXxNYxNZ with CASE one of {args.cases} (got '{item}')")
    grids[case].append(grid)
for case in grids:
    grids[case] = grids[case] or DEFAULT_GRIDS[case]


def scene_text(case, grid):
    nx, ny, nz = (int(n) for n in grid.split("x"))
    if case == "closed":
        turnover = 1.0  # delta / u_tau in wall units
        body = f"""[domain]
lx = {2 * math.pi!r}
ly = 2.0
lz = {math.pi!r}
[fluid]
enabled = true
top = "no_slip"
density = 1.0
viscosity = {1 / 395!r}
forcing = "pressure_gradient"
pressure_gradient = 1.0
bulk_velocity = 15.8
"""
        dt_max = 0.05
    else:
        turnover = 0.025 / 0.016
        body = """[domain]
lx = 0.4
ly = 0.025
lz = 0.1
[fluid]
enabled = true
forcing = "flow_rate"
bulk_velocity = 0.28
"""
        dt_max = 0.01
    end = args.turnovers * turnover
    return f"""# scripts/bench channel: {case} channel on {grid}
[run]
end_time = {end!r}
dt = {dt_max!r}
progress_interval = 60
{body}nx = {nx}
ny = {ny}
nz = {nz}
stretching = 2.5
statistics_from = {0.5 * end!r}
statistics_every = 5
[output]
timeseries_every = 100
"""


def barchan_run(scene, directory, settings=()):
    command = [os.path.join(args.build, "bin", "barchan"), "run", scene, "--out", directory, "--overwrite"]
    for setting in settings:
        command += ["--set", setting]
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)


def scene_times(scene):
    with open(scene, "rb") as f:
        values = tomllib.load(f)
    return values["run"]["end_time"], values["fluid"]["statistics_from"]


def run_paper_chain(grid):
    """The two links of the precursor chain; returns the paper link's directory and the chain's wall time."""
    nx, ny, nz = (int(n) for n in grid.split("x"))
    links = []
    for name, scene in (("spinup", "channel_spinup.toml"), ("precursor", "channel_precursor.toml")):
        scene = os.path.join(ROOT, "cases", scene)
        end, stats = scene_times(scene)
        settings = [f"run.end_time={end * args.paper_time_scale!r}",
                    f"fluid.statistics_from={stats * args.paper_time_scale!r}", *args.paper_set]
        directory = os.path.join(args.out, f"paper_{grid}_{name}")
        if links:
            settings += [f"fluid.initial_field={os.path.join(links[-1], 'fluid_final.field')}",
                         f"fluid.nx={nx}", f"fluid.ny={ny}", f"fluid.nz={nz}"]
        barchan_run(scene, directory, settings)
        links.append(directory)
    wall = 0.0
    for directory in links:
        with open(os.path.join(directory, "summary.json")) as f:
            wall += json.load(f)["wall_s"]
    return links[-1], wall


def steadiness(directory):
    """Re_tau against the paper's 400 and the relative change of the mean u_tau (and of U_b+ = U_b / u_tau
    with U_b held) from the first to the second half of the statistics window, from timeseries.csv."""
    with open(os.path.join(directory, "scene.toml"), "rb") as f:
        start = tomllib.load(f)["fluid"]["statistics_from"]
    with open(os.path.join(directory, "timeseries.csv")) as f:
        rows = [r for r in csv.DictReader(f) if float(r["time"]) >= start]
    if len(rows) < 4:
        return {"u_tau_drift": None, "u_b_plus_drift": None}
    half = len(rows) // 2
    first = [float(r["friction_velocity"]) for r in rows[:half]]
    second = [float(r["friction_velocity"]) for r in rows[half:]]
    mean_first, mean_second = sum(first) / len(first), sum(second) / len(second)
    return {"u_tau_drift": (mean_second - mean_first) / mean_first,
            "u_b_plus_drift": mean_first / mean_second - 1.0}


def run_one(case, grid):
    os.makedirs(args.out, exist_ok=True)
    if case == "paper":
        directory, wall = run_paper_chain(grid)
        return case, grid, directory, wall
    directory = os.path.join(args.out, f"{case}_{grid}")
    scene = os.path.join(args.out, f"{case}_{grid}.toml")
    with open(scene, "w") as f:
        f.write(scene_text(case, grid))
    barchan_run(scene, directory)
    return case, grid, directory, None


reference = channel_profiles.read_mkm(args.mkm)
if reference is None:
    print("bench channel: MKM files not found (--mkm); U+ from the table of docs/physics.md section 3.4, no u_rms+", file=sys.stderr)
jobs = [(c, g) for c in args.cases for g in grids[c]]
with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
    finished = list(pool.map(lambda job: run_one(*job), jobs))

runs = []
for case, grid, directory, chain_wall in finished:
    figures, profile = channel_profiles.evaluate(directory, reference, closed=case == "closed")
    run = {"case": case, **figures, "profile": profile}
    if case == "paper":
        steady = steadiness(directory)
        run.update(chain_wall_s=chain_wall, **steady,
                   re_tau_error=(figures["re_tau"] - PAPER_RE_TAU) / PAPER_RE_TAU)
        run["steady"] = (abs(run["re_tau_error"]) <= STEADY_RE_TAU_TOLERANCE and steady["u_tau_drift"] is not None
                         and abs(steady["u_tau_drift"]) <= STEADY_DRIFT_TOLERANCE)
    runs.append(run)

result = {"bench": "channel", "turnovers": args.turnovers, "reference": "Moser, Kim & Mansour 1999, Re_tau 392",
          "runs": runs}
with open(os.path.join(args.out, "channel.json"), "w") as f:
    json.dump(result, f, indent=1)

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for case, marker in (("closed", "o"), ("open", "s"), ("paper", "^")):
        for key, style, what in (("u_plus_max_abs_error", "-", "U+"), ("u_rms_plus_max_abs_error", ":", "u_rms+")):
            pts = sorted((r["wall_s"], 100 * r[key]) for r in runs if r["case"] == case and r[key] is not None)
            if pts:
                ax.plot(*zip(*pts), marker=marker, ls=style, label=f"{case}: max |{what} error|, y+ <= 200")
    ax.axhline(3, color="grey", ls=":", label="goal for U+: 3 %")
    ax.set(xlabel="wall time [s] (one core each)", ylabel="error against MKM [%]", xscale="log",
           title="channel: run time against error")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, "channel_cost.png"), dpi=120)
    channel_profiles.plot([(f"{r['case']} {r['grid']}", r["profile"]) for r in runs], reference,
                          os.path.join(args.out, "channel_profiles.png"))
except ImportError:
    print("bench channel: matplotlib missing, no PNG", file=sys.stderr)

LAST_LINE_KEYS = ("case", "grid", "cells", "wall_s", "re_tau", "u_plus_max_abs_error", "u_rms_plus_max_abs_error",
                  "u_rms_plus_peak_error", "chain_wall_s", "re_tau_error", "u_tau_drift", "steady")
print(json.dumps({"bench": "channel", "runs": [{k: r[k] for k in LAST_LINE_KEYS if k in r} for r in runs]}))
