#!/usr/bin/python3
"""scripts/bench fluid: barchan's LES and OpenFOAM's pimpleFoam LES (channel395 tutorial), same run.

Runs perf/fluid.cpp (the turbulent half channel, NXxNYxNZ cells, median of its repeats), the stream
benchmark (for the roofline fraction: cell-steps/s x bytes per cell-step / bandwidth), then the
OpenFOAM v1912 tutorial incompressible/pimpleFoam/LES/channel395 (60000 cells, WALE) unchanged but
for its end time (STEPS + 1 steps; the first, with its solver set-up, is not timed), no field writes
and no function objects, one rank, twice: with glibc's default malloc and with its mmap/trim
thresholds raised (which keeps the per-step temporary fields' pages). Each pimpleFoam output line is
time-stamped as it arrives (it flushes at every "Time = "); the timed span runs from the second
"Time = " to "End". Prints one JSON line last.
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--build", required=True, help="barchan build directory (bin/bench_fluid)")
parser.add_argument("--grid", default="40x30x50", help="barchan's grid NXxNYxNZ")
parser.add_argument("--steps", type=int, default=20)
parser.add_argument("--repeats", type=int, default=3)
parser.add_argument("--no-peer", action="store_true", help="skip OpenFOAM")
args = parser.parse_args()

TUTORIAL = "/usr/share/doc/openfoam-examples/examples/incompressible/pimpleFoam/LES/channel395"


def last_json(command):
    out = subprocess.run(command, check=True, stdout=subprocess.PIPE, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def openfoam_env():
    """The environment of Debian's OpenFOAM bashrc (its complaints about missing helpers discarded)."""
    dump = subprocess.run(["bash", "-c", "source /usr/share/openfoam/etc/bashrc >/dev/null 2>&1; env -0"],
                          stdout=subprocess.PIPE, check=True).stdout
    return dict(item.split("=", 1) for item in dump.decode().split("\0") if "=" in item)


def run_pimplefoam(work, env, steps):
    """Time `steps` steady pimpleFoam steps; returns (cells, seconds)."""
    case = os.path.join(work, "channel395")
    shutil.rmtree(case, ignore_errors=True)
    shutil.copytree(TUTORIAL, case)
    env = dict(env, PWD=case)  # OpenFOAM warns on stdout when PWD is not the working directory
    subprocess.run("gunzip -f 0/*.gz", shell=True, cwd=case, check=False)
    dt = subprocess.run(["foamDictionary", "-entry", "deltaT", "-value", "system/controlDict"], cwd=case,
                        env=env, check=True, stdout=subprocess.PIPE, text=True).stdout.strip()
    for entry, value in (("endTime", repr((steps + 1) * float(dt))), ("writeInterval", "100000000")):
        subprocess.run(["foamDictionary", "-entry", entry, "-set", value, "system/controlDict"], cwd=case,
                       env=env, check=True, stdout=subprocess.DEVNULL)
    mesh = subprocess.run(["blockMesh"], cwd=case, env=env, check=True, stdout=subprocess.PIPE, text=True).stdout
    cells = int(re.search(r"nCells:\s*(\d+)", mesh).group(1))
    stamps = []
    with subprocess.Popen(["pimpleFoam", "-noFunctionObjects"], cwd=case, env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, bufsize=1) as p:
        for line in p.stdout:
            now = time.perf_counter()
            if line.startswith("Time = "):
                stamps.append(("time", now))
            elif line.strip() == "End":
                stamps.append(("end", now))
    if p.returncode != 0:
        sys.exit(f"bench fluid: pimpleFoam failed (exit {p.returncode}) in {case}")
    times = [t for kind, t in stamps if kind == "time"]
    ends = [t for kind, t in stamps if kind == "end"]
    if len(times) != steps + 1 or not ends:
        sys.exit(f"bench fluid: expected {steps + 1} pimpleFoam steps and End, got {len(times)}")
    return cells, ends[-1] - times[1]


ours = last_json([os.path.join(args.build, "bin", "bench_fluid"), "--grid", args.grid, "--steps",
                  str(args.steps), "--repeats", str(args.repeats)])
stream = last_json([os.path.join(args.build, "bin", "bench_stream")])
result = {"bench": "fluid", "cells": ours["cells"], "steps": args.steps,
          "cell_steps_per_s": ours["cell_steps_per_s"]}
if args.no_peer or shutil.which("pimpleFoam") is None:
    if not args.no_peer:
        print("bench fluid: pimpleFoam not found (apt-get install openfoam openfoam-examples)", file=sys.stderr)
    result.update(peer=None, peer_cell_steps_per_s=None, ratio=None)
else:
    work = tempfile.mkdtemp(prefix="barchan_bench_fluid_")
    env = openfoam_env()
    cells, seconds = run_pimplefoam(work, env, args.steps)
    tuned = dict(env, MALLOC_MMAP_THRESHOLD_=str(64 << 20), MALLOC_TRIM_THRESHOLD_=str(256 << 20))
    _, seconds_tuned = run_pimplefoam(work, tuned, args.steps)
    shutil.rmtree(work)
    peer = cells * args.steps / seconds_tuned
    result.update(peer="openfoam v1912 pimpleFoam", peer_cell_steps_per_s=peer,
                  ratio=ours["cell_steps_per_s"] / peer,
                  peer_cells=cells,
                  peer_cell_steps_per_s_default_malloc=cells * args.steps / seconds,
                  ratio_default_malloc=ours["cell_steps_per_s"] * seconds / (cells * args.steps))
bandwidth = stream["gb_per_s"] * 1e9
result.update(phases=ours["phases"],
              roofline_fraction=ours["cell_steps_per_s"] * ours["bytes_per_cell_step"] / bandwidth,
              bytes_per_cell_step=ours["bytes_per_cell_step"], stream_gb_per_s=stream["gb_per_s"],
              grid=ours["grid"], poisson=ours["poisson"], backend=ours["backend"])
print(json.dumps(result))
