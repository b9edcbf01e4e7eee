#!/usr/bin/python3
"""Channel-flow profiles of barchan runs against the MKM DNS (Re_tau 392), in wall units.

As a command: perf/channel_profiles.py RUN_DIR [RUN_DIR ...] --out PNG [--mkm DIR] plots U+ (log y+)
and the rms velocities of each run's fluid_statistics.csv beside MKM's. As a module (perf/channel.py)
it reads runs and the reference. A closed channel (summary.json: results.fluid.top = no_slip) is
folded about its centre plane.
"""
import argparse
import bisect
import json
import math
import os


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
    parser.add_argument("--out", required=True, help="PNG to write")
    here = os.path.dirname(os.path.abspath(__file__))
    parser.add_argument("--mkm", default=os.path.join(here, "..", "..", "shared", "reference", "mkm_chan395"))
    a = parser.parse_args()
    plot([(os.path.basename(os.path.normpath(d)), read_run(d)[0]) for d in a.runs], read_mkm(a.mkm), a.out)
