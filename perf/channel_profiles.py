#!/usr/bin/python3
"""Channel-flow profiles of barchan runs against the MKM DNS (Re_tau 392), in wall units.

As a command: perf/channel_profiles.py RUN_DIR [RUN_DIR ...] [--out PNG] [--mkm DIR] prints one JSON
line per run with its errors against MKM (evaluate) and plots U+ (log y+) and the rms velocities of
each run's fluid_statistics.csv beside MKM's. As a module (perf/channel.py) it reads runs, the
reference and the errors. A closed channel (summary.json: results.fluid.top = no_slip) is folded
about its centre plane.
"""
import argparse
import bisect
import json
import math
import os
import tomllib

Y_PLUS = [1, 5, 10, 20, 30, 50, 100, 200]  # where the errors are taken
MKM_U_PLUS = [0.998, 4.820, 8.440, 12.007, 13.493, 14.856, 16.534, 18.553]  # docs/physics.md section 3.4
MKM_U_RMS_PEAK = (14.2, 2.74)  # y+ and u_rms+ of MKM's peak (docs/physics.md section 3.4)


def read_table(path):
    rows = []
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            rows.append([float(x) for x in line.split()])
    return rows


def interpolate(xs, ys, x):
    """Linear interpolation of (xs, ys) at x (xs increasing), None beyond the last point."""
    if x > xs[-1]:
        return None
    i = min(max(bisect.bisect_left(xs, x), 1), len(xs) - 1)
    t = (x - xs[i - 1]) / (xs[i] - xs[i - 1])
    return ys[i - 1] + t * (ys[i] - ys[i - 1])


def read_mkm(directory):
    """MKM's y+, U+ and the three rms velocities (chan395.means, chan395.reystress), or None."""
    if not directory or not os.path.exists(os.path.join(directory, "chan395.means")):
        return None
    means = read_table(os.path.join(directory, "chan395.means"))
    stress = read_table(os.path.join(directory, "chan395.reystress"))
    return {"y_plus": [r[1] for r in means], "U_plus": [r[2] for r in means],
            "u_rms_plus": [math.sqrt(max(r[2], 0)) for r in stress],
            "v_rms_plus": [math.sqrt(max(r[3], 0)) for r in stress],
            "w_rms_plus": [math.sqrt(max(r[4], 0)) for r in stress]}


def read_run(directory, closed=None):
    """The run's profiles in wall units, folded when closed (None: as its summary.json says), and
    its summary.json."""
    with open(os.path.join(directory, "fluid_statistics.csv")) as f:
        lines = [l for l in f if not l.startswith("#")]
    header = lines[0].strip().split(",")
    rows = [dict(zip(header, (float(x) for x in line.split(",")))) for line in lines[1:]]
    with open(os.path.join(directory, "summary.json")) as f:
        summary = json.load(f)
    keys = ["y_plus", "U_plus", "u_rms_plus", "v_rms_plus", "w_rms_plus", "uv_plus"]
    if closed is None:
        closed = summary["results"]["fluid"].get("top") == "no_slip"
    if closed:
        n = len(rows)
        rows = [{k: (rows[j][k] if k == "y_plus" else
                     0.5 * (rows[j][k] + (-1 if k == "uv_plus" else 1) * rows[n - 1 - j][k])) for k in keys}
                for j in range(n // 2)]
    return {k: [r[k] for r in rows] for k in keys}, summary


def evaluate(directory, mkm, closed=None):
    """A run's figures against MKM (mkm from read_mkm, or None: U+ from docs/physics.md section 3.4, no rms):
    grid spacing in wall units, relative errors of U+ and u_rms+ at Y_PLUS, their largest
    magnitudes, and the error of u_rms+ at MKM's peak. Also returns the profile."""
    profile, summary = read_run(directory, closed)
    fluid = summary["results"]["fluid"]
    with open(os.path.join(directory, "scene.toml"), "rb") as f:
        scene = tomllib.load(f)
    nu = scene["fluid"]["viscosity"]
    ut = fluid["friction_velocity_mean_m_s"]
    nx, _, nz = fluid["grid"]

    def at(key, y):
        return interpolate(profile["y_plus"], profile[key], y)

    ref_u = [interpolate(mkm["y_plus"], mkm["U_plus"], y) for y in Y_PLUS] if mkm else MKM_U_PLUS
    ref_rms = [interpolate(mkm["y_plus"], mkm["u_rms_plus"], y) for y in Y_PLUS] if mkm else None
    err_u = [None if at("U_plus", y) is None else (at("U_plus", y) - r) / r for y, r in zip(Y_PLUS, ref_u)]
    err_rms = ([None if at("u_rms_plus", y) is None else (at("u_rms_plus", y) - r) / r
                for y, r in zip(Y_PLUS, ref_rms)] if ref_rms else [None] * len(Y_PLUS))
    finite_u = [abs(e) for e in err_u if e is not None]
    finite_rms = [abs(e) for e in err_rms if e is not None]
    peak = at("u_rms_plus", MKM_U_RMS_PEAK[0])
    return {"grid": f"{nx}x{fluid['grid'][1]}x{nz}", "cells": fluid["cells"], "wall_s": summary["wall_s"],
            "sim_time": summary["sim_time"], "steps": summary["steps"],
            "cell_steps_per_s": summary["cell_steps_per_s"], "re_tau": fluid["re_tau"],
            "re_bulk": fluid["re_bulk"], "dx_plus": scene["domain"]["lx"] / nx * ut / nu,
            "dz_plus": scene["domain"]["lz"] / nz * ut / nu, "first_cell_y_plus": fluid["first_cell_y_plus"],
            "y_plus": Y_PLUS, "u_plus_error": err_u, "u_rms_plus_error": err_rms,
            "u_plus_max_abs_error": max(finite_u) if finite_u else None,
            "u_rms_plus_max_abs_error": max(finite_rms) if finite_rms else None,
            "u_rms_plus_peak_error": None if peak is None else (peak - MKM_U_RMS_PEAK[1]) / MKM_U_RMS_PEAK[1]
            }, profile


def plot(runs, mkm, path):
    """runs: list of (label, profile); writes a PNG of U+ and the rms velocities."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax_u, ax_rms) = plt.subplots(1, 2, figsize=(11, 4.5))
    for label, p in runs:
        line, = ax_u.semilogx(p["y_plus"], p["U_plus"], label=label)
        ax_rms.plot(p["y_plus"], p["u_rms_plus"], color=line.get_color(), label=f"{label} u")
        ax_rms.plot(p["y_plus"], p["v_rms_plus"], color=line.get_color(), ls="-.")
        ax_rms.plot(p["y_plus"], p["w_rms_plus"], color=line.get_color(), ls=":")
    if mkm:
        ax_u.semilogx(mkm["y_plus"][1:], mkm["U_plus"][1:], "k--", label="MKM DNS")
        for key, ls in (("u_rms_plus", "--"), ("v_rms_plus", "-."), ("w_rms_plus", ":")):
            ax_rms.plot(mkm["y_plus"], mkm[key], "k", ls=ls, label="MKM " + key[0] if key == "u_rms_plus" else None)
    y = [0.5, 400]
    ax_u.semilogx(y, [2.5 * math.log(v) + 5.5 for v in y], color="grey", lw=0.5, label="2.5 ln y+ + 5.5")
    ax_u.set(xlabel="y+", ylabel="U+", xlim=(0.5, 400), ylim=(0, 25), title="mean velocity")
    ax_rms.set(xlabel="y+", ylabel="rms+ (u solid, v dash-dot, w dotted)", xlim=(0, 200),
               title="rms velocities")
    for ax in (ax_u, ax_rms):
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="run output directories")
    parser.add_argument("--out", help="PNG to write")
    here = os.path.dirname(os.path.abspath(__file__))
    parser.add_argument("--mkm", default=os.path.join(here, "..", "..", "shared", "reference", "mkm_chan395"))
    a = parser.parse_args()
    reference = read_mkm(a.mkm)
    runs = []
    for d in a.runs:
        figures, profile = evaluate(d, reference)
        print(json.dumps({"run": d, **figures}))
        runs.append((os.path.basename(os.path.normpath(d)), profile))
    if a.out:
        plot(runs, reference, a.out)
