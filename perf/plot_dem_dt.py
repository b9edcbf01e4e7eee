"""Plots the DEM time-step study (perf/dem_dt.cpp): restitution, the oblique impact's tangential
restitution and the settled pile height against dt / t_R, the springs in double and (where run)
in float, with the settling wall time and LIGGGHTS' restitution at 0.2 t_R.
Usage: /usr/bin/python3 perf/plot_dem_dt.py TABLE.csv OUT.png"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STYLE = {"double": ("o-", None), "float": ("x--", "none")}


def series(rows, history, seed="7"):
    return [r for r in rows if r["history"] == history and r["pile_seed"] == seed]


def main(table, png):
    rows = list(csv.DictReader(open(table)))
    histories = [h for h in ("double", "float") if series(rows, h)]
    fig, (ax_e, ax_t, ax_h) = plt.subplots(1, 3, figsize=(15, 4))
    for history in histories:
        chosen = series(rows, history)
        f = [float(r["dt_over_rayleigh"]) for r in chosen]
        marker, _ = STYLE[history]
        for target, key, colour in ((0.1, "e_0.1", "C0"), (0.5, "e_0.5", "C1")):
            error = [100 * (float(r[key]) / target - 1) for r in chosen]
            ax_e.plot(f, error, marker, color=colour, label=f"barchan, e = {target}, {history}")
        ax_t.plot(f, [float(r["oblique_tangential_0.5"]) for r in chosen], marker, color="C4",
                  label=f"tangential, {history}")
        ax_t.plot(f, [float(r["oblique_normal_0.5"]) for r in chosen], marker, color="C5",
                  label=f"normal, {history}")
    # LIGGGHTS 3.8 at 0.2 t_R (docs/benchmarks.md): e = 0.093 for 0.1 and 0.508 for 0.5.
    ax_e.plot([0.2], [100 * (0.093 / 0.1 - 1)], "s", color="C0", mfc="none", label="LIGGGHTS, e = 0.1")
    ax_e.plot([0.2], [100 * (0.508 / 0.5 - 1)], "s", color="C1", mfc="none", label="LIGGGHTS, e = 0.5")
    ax_e.axhline(0, color="k", lw=0.5)
    ax_e.set_xlabel("DEM step dt / t_R")
    ax_e.set_ylabel("restitution error [%]")
    ax_e.set_title("head-on impact, d = 0.2 mm")
    ax_e.legend(fontsize=7)
    ax_t.set_xlabel("DEM step dt / t_R")
    ax_t.set_ylabel("restitution")
    ax_t.set_title("oblique impact (30 deg), e = 0.5, mu = 0.6")
    ax_t.legend(fontsize=7)

    reference = series(rows, histories[0])
    h0 = float(reference[0]["pile_height_m"])
    for history, seed, colour in (("double", "7", "C2"), ("float", "7", "C6"), ("double", "8", "C7")):
        chosen = series(rows, history, seed)
        if not chosen:
            continue
        f = [float(r["dt_over_rayleigh"]) for r in chosen]
        ax_h.plot(f, [100 * (float(r["pile_height_m"]) / h0 - 1) for r in chosen],
                  STYLE[history][0], color=colour, label=f"{history}, seed {seed}")
    ax_h.set_xlabel("DEM step dt / t_R")
    ax_h.set_ylabel(f"pile height vs the first at dt = {float(reference[0]['dt_over_rayleigh']):g} t_R [%]")
    ax_h.set_title("settled pile")
    ax_h.legend(fontsize=7, loc="upper left")
    wall = ax_h.twinx()
    f = [float(r["dt_over_rayleigh"]) for r in reference]
    wall.plot(f, [float(r["settle_wall_s"]) for r in reference], "^:", color="C3")
    wall.set_ylabel(f"settling wall time, {histories[0]} [s]", color="C3")
    fig.tight_layout()
    fig.savefig(png, dpi=120)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
