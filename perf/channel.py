#!/usr/bin/python3
"""scripts/bench channel: turbulent channel flow against the MKM DNS, run time against error.

Two flows, each on several grids, run with the barchan executable to a statistically steady state:
  closed  the closed channel at Re_tau = 395 (MKM's case) in wall units: delta = 1, u_tau = 1,
          nu = 1/395, box 2 pi x 2 x pi, no-slip walls, fixed mean pressure gradient 1;
  open    the paper's half channel (0.4 x 0.025 x 0.1 m, free-slip top) at Re_b = 14000 with the
          flow-rate forcing (Re_tau about 400 follows).
Each run starts from the laminar profile with perturbations and averages its statistics over the
second half of its time (in eddy turnovers delta / u_tau). U+ and u_rms+ are compared with
Moser, Kim & Mansour (1999) at y+ = 1, 5, 10, 20, 30, 50, 100, 200 (the closed channel folded about
its centre plane); the open channel is compared there too (near-wall and log region). Writes
OUT/channel.json, OUT/channel_cost.png (run time against error), OUT/channel_profiles.png and one
JSON line last.
"""
import argparse
import concurrent.futures
import json
import math
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import channel_profiles  # noqa: E402


parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--build", required=True, help="barchan build directory (bin/barchan)")
parser.add_argument("--out", required=True, help="output directory")
parser.add_argument("--mkm", help="directory with chan395.means and chan395.reystress")
parser.add_argument("--cases", nargs="+", default=["closed", "open"], choices=["closed", "open"])
parser.add_argument("--grid", action="append", default=[],
                    help="CASE=NXxNYxNZ (repeatable; default: two grids per case)")
parser.add_argument("--turnovers", type=float, default=30.0,
                    help="run length in eddy turnovers delta/u_tau (statistics over the second half)")
parser.add_argument("--jobs", type=int, default=2, help="runs at once (one core each)")
args = parser.parse_args()

DEFAULT_GRIDS = {"closed": ["32x48x32", "48x48x48"], "open": ["64x32x32", "96x40x48"]}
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


def run_one(case, grid):
    directory = os.path.join(args.out, f"{case}_{grid}")
    os.makedirs(args.out, exist_ok=True)
    scene = os.path.join(args.out, f"{case}_{grid}.toml")
    with open(scene, "w") as f:
        f.write(scene_text(case, grid))
    subprocess.run([os.path.join(args.build, "bin", "barchan"), "run", scene, "--out", directory,
                    "--overwrite"], check=True, stdout=subprocess.DEVNULL)
    return case, grid, directory


reference = channel_profiles.read_mkm(args.mkm)
if reference is None:
    print("bench channel: MKM files not found (--mkm); U+ from the table of docs/physics.md section 3.4, no u_rms+", file=sys.stderr)
jobs = [(c, g) for c in args.cases for g in grids[c]]
with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
    finished = list(pool.map(lambda job: run_one(*job), jobs))

runs = []
for case, grid, directory in finished:
    figures, profile = channel_profiles.evaluate(directory, reference, closed=case == "closed")
    runs.append({"case": case, **figures, "profile": profile})

result = {"bench": "channel", "turnovers": args.turnovers, "reference": "Moser, Kim & Mansour 1999, Re_tau 392",
          "runs": runs}
with open(os.path.join(args.out, "channel.json"), "w") as f:
    json.dump(result, f, indent=1)

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for case, marker in (("closed", "o"), ("open", "s")):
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

print(json.dumps({"bench": "channel", "runs": [{k: r[k] for k in ("case", "grid", "cells", "wall_s", "re_tau",
                  "u_plus_max_abs_error", "u_rms_plus_max_abs_error", "u_rms_plus_peak_error")} for r in runs]}))
