#!/usr/bin/python3
"""scripts/bench bedload: sediment flux on a flat bed at the paper's Shields number.

Two runs of the barchan executable:
  bed      cases/bedload_bed.toml: a flat bed of the paper's grains settles (DEM only);
  bedload  cases/bedload.toml: water sheared over that bed at u* = 0.016 m/s (theta = 0.087 at
           d = 0.2 mm), two-way coupled; the pressure gradient, the laminar start's floor and its
           mean velocity are set from the bed surface measured here.
The bed surface y_bed is where the plane-averaged solid fraction (exact sphere-slab volumes) falls
to half the bed's. The flux per unit width q(t) = sum(V_p u_p) / (Lx Lz) comes from timeseries.csv;
its plateau is the mean over the last half of the run (with the standard error of the mean of
that half in ten blocks). It is compared with the bedload laws (q* = q / sqrt((s - 1) g d^3) at the
mean diameter d):
  Wong & Parker (2006)         q* = 3.97 (theta - 0.0495)^1.5
  Meyer-Peter & Mueller (1948) q* = 8 (theta - 0.047)^1.5
Both are calibrated on gravel rivers, so the comparison is one of order of magnitude (docs/physics.md section 4.4).
Writes OUT/bedload.json, OUT/bedload_flux.png and one JSON line last.

With --cost-only T it measures the coupled step's cost instead: T simulated seconds of the same
flow, R times each (--repeats), with explicit and semi-implicit drag at the default filter and the
semi-implicit drag at filter half widths 1.5 and 2.5 d; medians of the wall time, fluid steps, the
coupling's share and the cost split, and the smallest voidage a grain saw, in OUT/bedload_cost.json
and the JSON line.
"""
import statistics
import argparse
import csv
import json
import math
import os
import subprocess
import sys
import time

import bedload_flow
from bedload_flow import G, NU, RHO_F, RHO_P

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--build", required=True, help="barchan build directory (bin/barchan)")
parser.add_argument("--out", required=True, help="output directory")
parser.add_argument("--end-time", type=float, default=1.5, help="simulated seconds of flow")
parser.add_argument("--bed-grains", type=int, default=0,
                    help="grains in the bed (0: the scene's 7000; fewer for a smoke test)")
parser.add_argument("--shields", type=float, default=0.087, help="Shields number of the flow")
parser.add_argument("--cost-only", type=float, default=0.0, metavar="T",
                    help="measure the step's cost over T simulated seconds instead of the flux")
parser.add_argument("--repeats", type=int, default=3, help="runs per variant with --cost-only")
parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="extra_sets",
                    help="a scene override for every flow run (repeatable), e.g. "
                         "coupling.formulation=volume_averaged")
args = parser.parse_args()

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
exe = os.path.join(args.build, "bin", "barchan")
os.makedirs(args.out, exist_ok=True)

def run(scene, out, sets):
    command = [exe, "run", os.path.join(root, "cases", scene), "--out", out, "--overwrite"]
    for s in sets:
        command += ["--set", s]
    start = time.time()
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"bench bedload: {scene} failed ({done.returncode}): {done.stderr.strip()}")
    return time.time() - start


def flux_series(path):
    t, q = [], []
    with open(path) as f:
        for r in csv.DictReader(f):
            t.append(float(r["time"]))
            q.append(float(r["bed_averaged_flux_m2_s"]))
    return t, q


# 1. The bed.
bed_dir = os.path.join(args.out, "bed")
bed_sets = [f"insert[1].count={args.bed_grains}"] if args.bed_grains else []
bed_wall = run("bedload_bed.toml", bed_dir, bed_sets)
bed = bedload_flow.flow(os.path.join(bed_dir, "grains_final.csv"), args.shields)
grains, y_bed, packing, d_mean = bed["grains"], bed["y_bed"], bed["packing"], bed["d_mean"]

# 2. The flow at the Shields number asked for, at the mean diameter.
u_star, depth = bed["u_star"], bed["depth"]
flow_dir = os.path.join(args.out, "flow")
flow_sets = [*bed["sets"],
             *args.extra_sets,
             f"run.end_time={args.end_time!r}"]
if args.cost_only > 0:
    variants = [("explicit drag, filter 2 d", ["coupling.implicit_drag=false"]),
                ("implicit drag, filter 2 d", ["coupling.implicit_drag=true"]),
                ("implicit drag, filter 1.5 d", ["coupling.implicit_drag=true", "coupling.filter_half_width=1.5"]),
                ("implicit drag, filter 2.5 d", ["coupling.implicit_drag=true", "coupling.filter_half_width=2.5"])]
    rows = []
    for name, extra in variants:
        runs = []
        for _ in range(args.repeats):
            sets = flow_sets[:-1] + [f"run.end_time={args.cost_only!r}"] + extra
            wall = run("bedload.toml", flow_dir, sets)
            with open(os.path.join(flow_dir, "summary.json")) as f:
                runs.append((wall, json.load(f)))
        coupling = [r["results"]["coupling"] for _, r in runs]
        rows.append({
            "variant": name,
            "wall_s_median": statistics.median(w for w, _ in runs),
            "fluid_steps": runs[0][1]["results"]["fluid"]["steps"],
            "coupling_fraction_median": statistics.median(c["coupling_fraction_of_step"] for c in coupling),
            "cost_split_s_median": {k: statistics.median(c["cost_split_s"][k] for c in coupling)
                                    for k in coupling[0]["cost_split_s"]},
            "smallest_voidage": coupling[0]["smallest_voidage"],
            "fluid_dt_limit_of_drag_exchange_s": coupling[0]["fluid_dt_limit_of_drag_exchange_s"],
            "formulation": coupling[0]["formulation"],
            "pressure_solve": coupling[0].get("pressure_solve"),
        })
    result = {"bench": "bedload", "mode": "cost", "simulated_s": args.cost_only, "sets": args.extra_sets,
              "repeats": args.repeats, "bed_grains": grains, "variants": rows}
    with open(os.path.join(args.out, "bedload_cost.json"), "w") as f:
        json.dump(result, f, indent=2)
    print(json.dumps(result, separators=(",", ":")))
    sys.exit(0)
flow_wall = run("bedload.toml", flow_dir, flow_sets)
with open(os.path.join(flow_dir, "summary.json")) as f:
    summary = json.load(f)
t, q = flux_series(os.path.join(flow_dir, "timeseries.csv"))

# Plateau: the last half, its standard error from ten blocks.
half = [qi for ti, qi in zip(t, q) if ti >= 0.5 * t[-1]]
plateau = sum(half) / len(half)
blocks = [half[i * len(half) // 10:(i + 1) * len(half) // 10] for i in range(10)]
means = [sum(b) / len(b) for b in blocks if b]
sem = math.sqrt(sum((m - plateau) ** 2 for m in means) / (len(means) * (len(means) - 1))) if len(means) > 1 else 0
scale = math.sqrt((RHO_P / RHO_F - 1) * G * d_mean ** 3)
laws = {"wong_parker": 3.97 * max(0.0, args.shields - 0.0495) ** 1.5 * scale,
        "meyer_peter_mueller": 8.0 * max(0.0, args.shields - 0.047) ** 1.5 * scale}
coupling = summary["results"]["coupling"]
result = {
    "bench": "bedload",
    "shields": args.shields,
    "u_star_m_s": u_star,
    "mean_diameter_m": d_mean,
    "bed_grains": grains,
    "bed_surface_m": y_bed,
    "bed_solid_fraction": packing,
    "simulated_s": t[-1],
    "q_plateau_m2_s": plateau,
    "q_plateau_standard_error_m2_s": sem,
    "q_wong_parker_m2_s": laws["wong_parker"],
    "q_meyer_peter_mueller_m2_s": laws["meyer_peter_mueller"],
    "ratio_to_wong_parker": plateau / laws["wong_parker"] if laws["wong_parker"] > 0 else None,
    "ratio_to_meyer_peter_mueller": plateau / laws["meyer_peter_mueller"] if laws["meyer_peter_mueller"] > 0 else None,
    "grains_left": summary["results"]["grains"]["count"],
    "bed_wall_s": bed_wall,
    "flow_wall_s": flow_wall,
    "wall_s_per_simulated_s": flow_wall / t[-1],
    "cost_split_s": coupling["cost_split_s"],
    "coupling_fraction_of_step": coupling["coupling_fraction_of_step"],
    "worst_momentum_balance_error": coupling["worst_momentum_balance_error"],
    "dem_dt_over_shortest_drag_time": coupling["dem_dt_over_shortest_drag_time"],
    "fluid_dt_limit_of_drag_exchange_s": coupling["fluid_dt_limit_of_drag_exchange_s"],
}
with open(os.path.join(args.out, "bedload.json"), "w") as f:
    json.dump(result, f, indent=2)

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t, q, lw=0.8, color="k", label="barchan q(t)")
    ax.axhline(plateau, color="k", ls="--", lw=1, label=f"plateau (last half) {plateau:.2e}")
    ax.axhline(laws["wong_parker"], color="tab:blue", lw=1, label=f"Wong-Parker {laws['wong_parker']:.2e}")
    ax.axhline(laws["meyer_peter_mueller"], color="tab:red", lw=1,
               label=f"Meyer-Peter-Mueller {laws['meyer_peter_mueller']:.2e}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("q [m$^2$/s]")
    ax.set_title(f"bedload on a flat bed, theta = {args.shields}, {grains} grains")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, "bedload_flux.png"), dpi=120)
except ImportError:
    print("bench bedload: matplotlib missing, no plot", file=sys.stderr)

print(json.dumps(result, separators=(",", ":")))
