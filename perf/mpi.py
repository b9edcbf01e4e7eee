#!/usr/bin/python3
"""scripts/bench mpi: the spatially decomposed DEM at 1 and 2 ranks, in the same run.

Settles one bed with perf/dem.cpp (one rank) and writes it as a data file, then times that very
bed at 1 and at 2 ranks (`mpiexec -n 2`, the bed cut between the ranks: docs/numerics.md,
"Spatial decomposition of the DEM"), the two alternating REPEATS times so that the host's noise
falls on both alike. Prints one JSON line last: the medians, speedup_2_ranks and the share of the
2-rank step spent exchanging grains (ghost refreshes and migrations). The peer, LIGGGHTS 3.8
(Debian's, built with MPI), runs the same bed with the same model at 1 and 2 ranks in the same
alternation (perf/liggghts/bed_run.in, its own "Loop time"; skipped with --no-peer or when it is
not installed). The coupled run and the fluid are not decomposed yet; their entries say so.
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

here = os.path.dirname(os.path.abspath(__file__))

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--build", required=True)
parser.add_argument("--particles", type=int, default=100000)
parser.add_argument("--steps", type=int, default=200, help="timed steps per run")
parser.add_argument("--repeats", type=int, default=3, help="runs at each rank count (alternating)")
parser.add_argument("--settle-steps", type=int, help="settling steps (bench_dem's default: the fall)")
parser.add_argument("--bed", help="a bed file bench_dem --write-bed wrote (skips the settling)")
parser.add_argument("--no-peer", action="store_true", help="skip LIGGGHTS")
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


runs = {1: [], 2: []}
peer_runs = {1: [], 2: []}
for _ in range(args.repeats):
    for ranks in (1, 2):
        runs[ranks].append(last_json([mpiexec] + flags + ["-n", str(ranks), bench, "--bed", bed,
                                      "--steps", str(args.steps), "--repeats", "1"]))
        if peer:
            peer_runs[ranks].append(peer_rate(ranks))
shutil.rmtree(work, ignore_errors=True)

rate = {k: statistics.median(r["particle_steps_per_s"] for r in v) for k, v in runs.items()}
exchange = statistics.median(
    sum(r["phases"].get(p, {"fraction": 0})["fraction"] for p in ("ghosts", "migration"))
    for r in runs[2])
two = runs[2][len(runs[2]) // 2]
not_yet = "not decomposed yet: every rank runs the whole fluid (issue 15)"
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
    "coupled": {"speedup_2_ranks": None, "status": not_yet},
    "fluid": {"speedup_2_ranks": None, "status": not_yet},
}
print(json.dumps(result))
