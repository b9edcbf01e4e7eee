"""The bedload flow over a settled bed (cases/bedload.toml after cases/bedload_bed.toml), shared by
scripts/bench bedload and scripts/bench mpi: the bed surface and the scene overrides that shear
water over it at a Shields number.

The bed surface y_bed is where the plane-averaged solid fraction (exact sphere-slab volumes) falls
to half the bed's. The flow: u* = sqrt(theta (rho_p - rho_f) g d / rho_f) at the mean diameter d,
the mean pressure gradient rho_f u*^2 / depth that holds it, and the laminar start's floor and
bulk velocity u*^2 depth / (3 nu) above y_bed.
"""
import csv
import math
import os

RHO_F, RHO_P, NU, G = 1000.0, 2500.0, 1.0e-6, 9.81
LX, LY, LZ = 0.010, 0.0052, 0.005  # cases/bedload*.toml [domain]


def read_grains(path):
    """(y, radius) of every grain of a grains_final.csv."""
    with open(path) as f:
        return [(float(r["y"]), float(r["radius"])) for r in csv.DictReader(f)]


def bed_surface(grains, slab=10e-6):
    """y where the plane-averaged solid fraction falls to half the bed's (bed: its lower half)."""
    n = int(LY / slab) + 1
    solid = [0.0] * n
    for y, r in grains:
        for k in range(max(0, int((y - r) / slab)), min(n, int((y + r) / slab) + 1)):
            lo, hi = max(k * slab, y - r), min((k + 1) * slab, y + r)
            if hi <= lo:
                continue
            # volume of the sphere between heights lo and hi: pi (r^2 s - s^3 / 3) for s = h - y
            cap = lambda s: math.pi * (r * r * s - s ** 3 / 3)
            solid[k] += cap(hi - y) - cap(lo - y)
    fraction = [v / (slab * LX * LZ) for v in solid]
    top = max(k for k in range(n) if fraction[k] > 0)
    packing = sum(fraction[top // 8: top // 2]) / max(1, top // 2 - top // 8)
    k = top
    while k > 0 and fraction[k] < 0.5 * packing:
        k -= 1
    return (k + 1) * slab, packing


def flow(bed_csv, shields):
    """The flow over the bed of `bed_csv` at `shields`: a dict of its figures and the scene
    overrides (`sets`) for cases/bedload.toml."""
    grains = read_grains(bed_csv)
    y_bed, packing = bed_surface(grains)
    d_mean = 2 * sum(r for _, r in grains) / len(grains)
    u_star = math.sqrt(shields * (RHO_P - RHO_F) * G * d_mean / RHO_F)
    depth = LY - y_bed
    sets = [f"grains.initial_state={os.path.abspath(bed_csv)}",
            f"fluid.pressure_gradient={RHO_F * u_star ** 2 / depth!r}",
            f"fluid.bulk_velocity={u_star ** 2 * depth / (3 * NU)!r}",
            f"fluid.laminar_floor={y_bed!r}"]
    return {"grains": len(grains), "y_bed": y_bed, "packing": packing, "d_mean": d_mean,
            "u_star": u_star, "depth": depth, "sets": sets}
