#!/usr/bin/python3
"""scripts/bench mpi: the spatially decomposed DEM at 1 and 2 ranks, in the same run.

Settles one bed with perf/dem.cpp (one rank) and writes it as a data file, then times that very
bed at 1 and at 2 ranks (`mpiexec -n 2`, the bed cut between the ranks: docs/numerics.md,
"Spatial decomposition of the DEM"), the two alternating REPEATS times so that the host's noise
falls on both alike. Prints one JSON line last: the medians, speedup_2_ranks and the share of the
2-rank step spent exchanging grains (ghost refreshes and migrations). The peer, LIGGGHTS 3.8
(Debian's, built with MPI), runs the same bed with the same model at 1 and 2 ranks in the same
alternation (perf/liggghts/bed_run.in, its own "Loop time"; skipped with --no-peer or when it is
not installed).

The coupled entry: the paper's grains sheared over a settled bed, two-way coupled
(cases/bedload.toml over cases/bedload_bed.toml's bed, at the bedload bench's Shields number,
perf/bedload_flow.py), run for --coupled-time simulated seconds at 1 and 2 ranks in the same
alternation: the DEM decomposed, the fluid cut into x slabs (docs/numerics.md, "Coupled runs on
several ranks"). Its rate is fluid steps per wall second of stepping (summary.json's wall_s less
the writing of outputs and the final checkpoint); the communication share is that of the DEM's
ghost refreshes and migrations and the fluid's halos, gathers, sums and transposes in the 2-rank
step.

The fluid entry: perf/fluid.cpp's channel on the paper's grid (--fluid-grid, 208 x 48 x 112), in
x slabs on 2 ranks (docs/numerics.md, "The fluid on several ranks"), and in 1 x 2 pencils (the
cut past the slabs' reach, timed here at equal ranks: `pencils_over_slabs`), in the same
alternation; the communication share is that of its halos, reductions and the Poisson solve's
transposes.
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

import bedload_flow

here = os.path.dirname(os.path.abspath(__file__))

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--build", required=True)
parser.add_argument("--particles", type=int, default=100000)
parser.add_argument("--steps", type=int, default=200, help="timed steps per run")
parser.add_argument("--repeats", type=int, default=3, help="runs at each rank count (alternating)")
parser.add_argument("--settle-steps", type=int, help="settling steps (bench_dem's default: the fall)")
parser.add_argument("--bed", help="a bed file bench_dem --write-bed wrote (skips the settling)")
parser.add_argument("--no-peer", action="store_true", help="skip LIGGGHTS")
parser.add_argument("--coupled-time", type=float, default=0.005,
                    help="simulated seconds of the coupled run (0: skip it)")
parser.add_argument("--coupled-bed", help="a settled bedload bed's grains_final.csv (skips settling)")
parser.add_argument("--coupled-bed-grains", type=int, default=0,
                    help="grains in the settled bed (0: the scene's 7000; fewer for a smoke test)")
parser.add_argument("--coupled-bed-time", type=float, default=0,
                    help="settle the bed at most this long (0: the scene's end_time)")
parser.add_argument("--fluid-grid", default="208x48x112",
                    help="NXxNYxNZ of the fluid entry (the paper's grid; 'none' skips it)")
parser.add_argument("--fluid-steps", type=int, default=10, help="timed fluid steps per run")
args = parser.parse_args()

bench = os.path.join(args.build, "bin", "bench_dem")
mpiexec = shutil.which("mpiexec")
if mpiexec is None:
    sys.exit("bench mpi: mpiexec not found (Debian package openmpi-bin)")
flags = ["--oversubscribe"] + (["--allow-run-as-root"] if os.geteuid() == 0 else [])


def last_json(command):
    out = subprocess.run(command, check=True, stdout=subprocess.PIPE, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


work = tempfile.mkdtemp(prefix="barchan_bench_mpi_")
bed = args.bed
if bed is None:
    bed = os.path.join(work, "bed.data")
    print(f"bench mpi: settling {args.particles} grains", file=sys.stderr)
    settle = [] if args.settle_steps is None else ["--settle-steps", str(args.settle_steps)]
    last_json([bench, "--particles", str(args.particles), "--steps", "1", "--repeats", "1",
               "--write-bed", bed] + settle)

peer = not args.no_peer and shutil.which("liggghts") is not None
box = {}
grains = 0
with open(bed) as f:
    for line in f:
        m = re.match(r"\s*(\S+)\s+(\S+)\s+([xyz])lo [xyz]hi", line)
        if m:
            box[m.group(3)] = m.group(2)
        m = re.match(r"\s*(\d+) atoms", line)
        if m:
            grains = int(m.group(1))
        if line.startswith("Atoms"):
            break


def peer_rate(ranks):
    """LIGGGHTS' particle-steps/s on `ranks` ranks, from its own loop time."""
    log = os.path.join(work, f"liggghts_{ranks}.log")
    variables = dict(bed=bed, E="5e6", nu="0.45", e="0.5", mu="0.6", dt="1.9e-6", skin="5e-5",
                     xhi=box["x"], yhi=box["y"], zhi=box["z"], steps=args.steps, repeats=1)
    command = [mpiexec] + flags + ["-n", str(ranks), "liggghts", "-in",
                                   os.path.join(here, "liggghts", "bed_run.in"), "-log", log,
                                   "-screen", "/dev/null", "-nocite"]
    for name, value in variables.items():
        command += ["-var", name, str(value)]
    subprocess.run(command, check=True, cwd=work, stdout=subprocess.DEVNULL)
    loops = re.findall(rf"Loop time of (\S+) on {ranks} procs for {args.steps} steps",
                       open(log).read())
    if len(loops) != 1:
        sys.exit(f"bench mpi: no timed LIGGGHTS run in {log}")
    return grains * args.steps / float(loops[0])


barchan = os.path.join(args.build, "bin", "barchan")
cases = os.path.join(os.path.dirname(here), "cases")


def run_scene(ranks, scene, out, sets):
    """summary.json of `barchan run` on `ranks` ranks."""
    command = [mpiexec] + flags + ["-n", str(ranks), barchan, "run", os.path.join(cases, scene),
                                   "--out", out, "--overwrite"]
    for s in sets:
        command += ["--set", s]
    done = subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if done.returncode != 0:
        sys.exit(f"bench mpi: {scene} on {ranks} ranks failed: {done.stderr.strip()[-400:]}")
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


coupled_sets = None
if args.coupled_time > 0:
    coupled_bed = args.coupled_bed
    if coupled_bed is None:  # settled on 2 ranks: a DEM-only scene decomposes
        print("bench mpi: settling the bedload bed", file=sys.stderr)
        bed_sets = ([f"insert[1].count={args.coupled_bed_grains}"]
                    if args.coupled_bed_grains else [])
        if args.coupled_bed_time > 0:
            bed_sets.append(f"run.end_time={args.coupled_bed_time!r}")
        run_scene(2, "bedload_bed.toml", os.path.join(work, "bedload_bed"), bed_sets)
        coupled_bed = os.path.join(work, "bedload_bed", "grains_final.csv")
    coupled_sets = bedload_flow.flow(coupled_bed, 0.087)["sets"] + [
        f"run.end_time={args.coupled_time!r}"]

runs = {1: [], 2: []}
peer_runs = {1: [], 2: []}
coupled_runs = {1: [], 2: []}
fluid_runs = {1: [], 2: [], "pencils": []}
bench_fluid = os.path.join(args.build, "bin", "bench_fluid")
for _ in range(args.repeats):
    for ranks in (1, 2):
        runs[ranks].append(last_json([mpiexec] + flags + ["-n", str(ranks), bench, "--bed", bed,
                                      "--steps", str(args.steps), "--repeats", "1"]))
        if peer:
            peer_runs[ranks].append(peer_rate(ranks))
        if coupled_sets:
            coupled_runs[ranks].append(run_scene(ranks, "bedload.toml",
                                                 os.path.join(work, f"coupled_{ranks}"),
                                                 coupled_sets))
        if args.fluid_grid != "none":
            fluid = [mpiexec] + flags + ["-n", str(ranks), bench_fluid, "--grid", args.fluid_grid,
                                         "--steps", str(args.fluid_steps), "--repeats", "1",
                                         "--warmup", "2"]
            fluid_runs[ranks].append(last_json(fluid))
            if ranks == 2:
                fluid_runs["pencils"].append(last_json(fluid + ["--z-ranks", "2"]))
shutil.rmtree(work, ignore_errors=True)


def coupled_entry():
    if not coupled_sets:
        return {"speedup_2_ranks": None, "status": "skipped (--coupled-time 0)"}

    def stepping_s(r):  # the run's wall time less its writing (the final checkpoint, outputs)
        return r["wall_s"] - sum(r["phases"].get(p, {"seconds": 0})["seconds"]
                                 for p in ("checkpoint", "output"))

    def median_run(summaries):  # the run of the median wall time
        return sorted(summaries, key=lambda r: r["wall_s"])[len(summaries) // 2]

    rate = {k: statistics.median(r["steps"] / stepping_s(r) for r in v)
            for k, v in coupled_runs.items()}
    two = median_run(coupled_runs[2])
    grains = two["results"]["grains"]
    dem_phases = grains["phase_seconds"]
    exchange = (sum(dem_phases.get(p, 0) for p in ("ghosts", "migration")) +
                two["results"]["fluid"]["communication_seconds"]) / stepping_s(two)
    return {
        "scene": "bedload (cases/bedload.toml over a settled bed)",
        "grains": grains["count"],
        "fluid_cells": two["results"]["fluid"]["cells"],
        "simulated_s": args.coupled_time,
        "fluid_steps": two["steps"],
        "repeats": args.repeats,
        "fluid_steps_per_s_1_rank": rate[1],
        "fluid_steps_per_s_2_ranks": rate[2],
        "speedup_2_ranks": rate[2] / rate[1],
        "communication_fraction_2_ranks": exchange,
        "phases_1_rank": median_run(coupled_runs[1])["phases"],
        "phases_2_ranks": two["phases"],
        "fluid": two["results"]["fluid"]["poisson"],
    }


def fluid_entry():
    if args.fluid_grid == "none":
        return {"speedup_2_ranks": None, "status": "skipped (--fluid-grid none)"}
    rate = {k: statistics.median(r["cell_steps_per_s"] for r in v) for k, v in fluid_runs.items()}
    two = sorted(fluid_runs[2], key=lambda r: r["cell_steps_per_s"])[len(fluid_runs[2]) // 2]
    return {
        "grid": args.fluid_grid,
        "cells": two["cells"],
        "steps": args.fluid_steps,
        "repeats": args.repeats,
        "cell_steps_per_s_1_rank": rate[1],
        "cell_steps_per_s_2_ranks": rate[2],
        "speedup_2_ranks": rate[2] / rate[1],
        "communication_fraction_2_ranks": two["communication_fraction"],
        "decomposed_2_ranks": two["decomposed"],
        "poisson_2_ranks": two["poisson"],
        "phases_2_ranks": two["phases"],
        "cell_steps_per_s_2_ranks_pencils": rate["pencils"],
        "pencils_over_slabs": statistics.median(
            p["cell_steps_per_s"] / s["cell_steps_per_s"]
            for p, s in zip(fluid_runs["pencils"], fluid_runs[2])),
        "communication_fraction_2_ranks_pencils": statistics.median(
            r["communication_fraction"] for r in fluid_runs["pencils"]),
        "poisson_2_ranks_pencils": fluid_runs["pencils"][0]["poisson"],
    }


rate = {k: statistics.median(r["particle_steps_per_s"] for r in v) for k, v in runs.items()}
exchange = statistics.median(
    sum(r["phases"].get(p, {"fraction": 0})["fraction"] for p in ("ghosts", "migration"))
    for r in runs[2])
two = runs[2][len(runs[2]) // 2]
result = {
    "bench": "mpi",
    "dem": {
        "particles": runs[1][0]["particles"],
        "steps": args.steps,
        "repeats": args.repeats,
        "particle_steps_per_s_1_rank": rate[1],
        "particle_steps_per_s_2_ranks": rate[2],
        "speedup_2_ranks": rate[2] / rate[1],
        "communication_fraction_2_ranks": exchange,
        "decomposition_2_ranks": two.get("decomposition"),
        "phases_2_ranks": two["phases"],
        "peer": "liggghts 3.8.0" if peer else None,
        "peer_particle_steps_per_s_1_rank": statistics.median(peer_runs[1]) if peer else None,
        "peer_particle_steps_per_s_2_ranks": statistics.median(peer_runs[2]) if peer else None,
        "peer_speedup_2_ranks":
            statistics.median(peer_runs[2]) / statistics.median(peer_runs[1]) if peer else None,
    },
    "coupled": coupled_entry(),
    "fluid": fluid_entry(),
}
print(json.dumps(result))
