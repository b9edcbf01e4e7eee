"""Plots the DEM time-step study (perf/dem_dt.cpp): restitution and settled pile height against
dt / t_R, with the settling wall time on a second axis, and LIGGGHTS' restitution at 0.2 t_R.
Usage: /usr/bin/python3 perf/plot_dem_dt.py TABLE.csv OUT.png"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(table, png):
    rows = list(csv.DictReader(open(table)))
    f = [float(r["dt_over_rayleigh"]) for r in rows]
    fig, (ax_e, ax_h) = plt.subplots(1, 2, figsize=(10, 4))
    for target, key, colour in ((0.1, "e_0.1", "C0"), (0.5, "e_0.5", "C1")):
        error = [100 * (float(r[key]) / target - 1) for r in rows]
        ax_e.plot(f, error, "o-", color=colour, label=f"barchan, e = {target}")
    # LIGGGHTS 3.8 at 0.2 t_R (issue 3): e = 0.093 for 0.1 and 0.508 for 0.5.
    ax_e.plot([0.2], [100 * (0.093 / 0.1 - 1)], "s", color="C0", mfc="none", label="LIGGGHTS, e = 0.1")
    ax_e.plot([0.2], [100 * (0.508 / 0.5 - 1)], "s", color="C1", mfc="none", label="LIGGGHTS, e = 0.5")
    ax_e.axhline(0, color="k", lw=0.5)
    ax_e.set_xlabel("DEM step dt / t_R")
    ax_e.set_ylabel("restitution error [%]")
    ax_e.set_title("head-on impact, d = 0.2 mm")
    ax_e.legend(fontsize=8)

    h0 = float(rows[0]["pile_height_m"])
    ax_h.plot(f, [100 * (float(r["pile_height_m"]) / h0 - 1) for r in rows], "o-", color="C2")
    ax_h.set_xlabel("DEM step dt / t_R")
    ax_h.set_ylabel(f"pile height vs dt = {f[0]:g} t_R [%]", color="C2")
    ax_h.set_title("settled pile")
    wall = ax_h.twinx()
    wall.plot(f, [float(r["settle_wall_s"]) for r in rows], "^--", color="C3")
    wall.set_ylabel("settling wall time [s]", color="C3")
    fig.tight_layout()
    fig.savefig(png, dpi=120)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
