#!/usr/bin/env python3
"""The fluid's strong-scaling model on N ranks (docs/benchmarks.md, "The fluid in pencils").

Counts what one fluid step (RK3, three Poisson solves) sends per rank on the cut
core/fluid/fluid_slabs.cpp chooses for N ranks (slabs while they fit, then the fewest z parts),
and models t(N) = t1 / N + V(N) / B + m(N) a: t1 the measured one-rank step, V the bytes a rank
sends, B a bandwidth, m the messages and a their latency. Prints a markdown table of the speedup
t1 / t(N) at two bandwidths.

    perf/fluid_scaling_model.py [--grid 208x48x112] [--t1 0.32] [--ranks 2,8,...]
"""
import argparse

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--grid", default="208x48x112", help="NXxNYxNZ (the paper's grid)")
parser.add_argument("--t1", type=float, default=0.32, help="one-rank fluid step, s (run 15)")
parser.add_argument("--ranks", default="2,8,16,32,57,64,128,256,512,1024,2048")
parser.add_argument("--bandwidths", default="0.66e9,5e9", help="B in bytes/s")
parser.add_argument("--latency", type=float, default=2e-6, help="a per message, s")
args = parser.parse_args()
nx, ny, nz = (int(n) for n in args.grid.split("x"))
nzh = nz // 2 + 1
FIELD_EXCHANGES = 22  # the velocity twice per substep, the pressure once, the viscosity once
SOLVES = 3  # Poisson solves per step, each transposing forward and back
REDUCTIONS = 49  # all-reduces and halo messages of latency only, per step (slabs' count)


def cut(ranks):
    """(x parts, z parts) as FluidSlabs chooses them, or None where no cut fits."""
    most_x, most_z = min(nx, nzh), min(nx, ny, nz)
    for z in range(1, ranks + 1):
        if ranks % z == 0 and ranks // z <= most_x and z <= most_z:
            return ranks // z, z
    return None


def volume_and_messages(px, pz):
    """Bytes a rank sends, and its messages, in one fluid step."""
    planes, depth = nx / px, nz / pz
    halo = 0.0
    messages = REDUCTIONS
    if px > 1:  # two x ghost planes of a block per field exchange
        halo += 2 * (ny + 2) * (depth + 2)
        messages += 2 * FIELD_EXCHANGES
    if pz > 1:  # two z ghost sheets, x ghost planes included
        halo += 2 * (planes + 2) * (ny + 2)
        messages += 2 * FIELD_EXCHANGES
    ranks = px * pz
    rows = 8 * nx * ny * nz / ranks * (pz - 1) / pz  # z cells for rows (real values)
    x = 16 * nx * ny * nzh / ranks * (px - 1) / px  # planes for z modes (complex)
    modes = 16 * nx * ny * nzh / ranks * (pz - 1) / pz  # rows for x modes (complex)
    transposes = 2 * SOLVES * (rows + x + modes)
    messages += 2 * SOLVES * (2 * (pz - 1) + (px - 1))
    return 8 * FIELD_EXCHANGES * halo + transposes, messages


bandwidths = [float(b) for b in args.bandwidths.split(",")]
print("| N | cut | MB sent per rank and step | messages | "
      + " | ".join(f"speedup, B = {b / 1e9:g} GB/s" for b in bandwidths) + " |")
print("| --- | --- | --- | --- | " + " | ".join("---" for _ in bandwidths) + " |")
for n in (int(r) for r in args.ranks.split(",")):
    c = cut(n)
    if c is None:
        print(f"| {n} | none fits | | | " + " | ".join("" for _ in bandwidths) + " |")
        continue
    v, m = volume_and_messages(*c)
    name = f"{c[0]} x slabs" if c[1] == 1 else f"{c[0]} x {c[1]} pencils"
    speedups = [args.t1 / (args.t1 / n + v / b + m * args.latency) for b in bandwidths]
    print(f"| {n} | {name} | {v / 1e6:.2f} | {m} | "
          + " | ".join(f"{s:.1f}" for s in speedups) + " |")
