#!/usr/bin/python3
"""scripts/bench dem: barchan's DEM and LIGGGHTS 3.8 on the same settled bed, in the same run.

Runs perf/dem.cpp (which settles the bed, writes it as a LIGGGHTS data file and times its own
steps), then LIGGGHTS (perf/liggghts/bed_run.in) on that file with the same model, time step, skin,
steps and repeats, one rank each. Prints one JSON line last: barchan's figures plus the peer's
particle-steps/s (median of its repeats, from its own "Loop time") and the ratio.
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
parser.add_argument("--bench-binary", required=True)
parser.add_argument("--particles", type=int, default=20000)
parser.add_argument("--steps", type=int, default=1000)
parser.add_argument("--repeats", type=int, default=3)
parser.add_argument("--settle-steps", type=int)
parser.add_argument("--batch", type=int, default=20,
                    help="barchan's substeps per batch (one status read each)")
parser.add_argument("--no-peer", action="store_true", help="skip LIGGGHTS")
parser.add_argument("--list", choices=["auto", "half", "full"], default="auto",
                    help="barchan's Verlet list")
parser.add_argument("--history", choices=["double", "float"], default="double",
                    help="barchan's contact springs (grains.history_precision)")
args = parser.parse_args()

work = tempfile.mkdtemp(prefix="barchan_bench_dem_")
bed = os.path.join(work, "bed.data")
command = [args.bench_binary, "--particles", str(args.particles), "--steps", str(args.steps),
           "--repeats", str(args.repeats), "--write-bed", bed, "--list", args.list, "--batch", str(args.batch),
           "--history", args.history]
if args.settle_steps is not None:
    command += ["--settle-steps", str(args.settle_steps)]
ours = json.loads(subprocess.run(command, check=True, stdout=subprocess.PIPE,
                                 text=True).stdout.strip().splitlines()[-1])

result = dict(ours)
result["peer"] = "liggghts 3.8.0"
if args.no_peer or shutil.which("liggghts") is None:
    if not args.no_peer:
        print("bench dem: liggghts not found (apt-get install liggghts); no peer figures",
              file=sys.stderr)
    result.update(peer=None, peer_particle_steps_per_s=None, ratio=None)
else:
    box = {}
    with open(bed) as f:
        for line in f:
            m = re.match(r"\s*(\S+)\s+(\S+)\s+([xyz])lo [xyz]hi", line)
            if m:
                box[m.group(3)] = m.group(2)
            if line.startswith("Atoms"):
                break
    log = os.path.join(work, "liggghts.log")
    variables = dict(bed=bed, E="5e6", nu="0.45", e="0.5", mu="0.6", dt="1.9e-6", skin="5e-5",
                     xhi=box["x"], yhi=box["y"], zhi=box["z"], steps=args.steps,
                     repeats=args.repeats)
    peer_command = ["liggghts", "-in", os.path.join(here, "liggghts", "bed_run.in"),
                    "-log", log, "-screen", "/dev/null", "-nocite"]
    for name, value in variables.items():
        peer_command += ["-var", name, str(value)]
    subprocess.run(peer_command, check=True, cwd=work, stdout=subprocess.DEVNULL)
    text = open(log).read()
    loops = [float(t) for t, s in re.findall(r"Loop time of (\S+) on 1 procs for (\d+) steps", text)
             if int(s) == args.steps]
    neighbours = [int(n) for n in re.findall(r"Total # of neighbors = (\d+)", text)]
    if len(loops) != args.repeats:
        sys.exit(f"bench dem: expected {args.repeats} timed LIGGGHTS runs, found {len(loops)}")
    peer_rate = args.particles * args.steps / statistics.median(loops)
    result.update(peer_particle_steps_per_s=peer_rate,
                  peer_particle_steps_per_s_best=args.particles * args.steps / min(loops),
                  peer_neighbors_per_particle=2 * neighbours[-1] / args.particles,
                  ratio=ours["particle_steps_per_s"] / peer_rate)
shutil.rmtree(work)
order = ["bench", "particles", "steps", "particle_steps_per_s", "peer", "peer_particle_steps_per_s",
         "ratio", "neighbors_per_particle", "bytes_per_particle", "bytes_per_grain_step_modelled",
         "phases", "launches_per_substep", "fences_per_substep", "deep_copies_per_substep",
         "allocations_per_substep"]
print(json.dumps({**{k: result[k] for k in order if k in result}, **result}))
