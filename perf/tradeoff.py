#!/usr/bin/python3
"""Run time against error for a coupled dune run (`scripts/bench tradeoff`).

The quickstart (cases/quickstart.toml, from its pile cases/quickstart_pile.toml) is run once at a
fine setting, the reference (REFERENCE below: the DEM step at 0.1 Rayleigh times instead of the
scene's 0.2, and the scene's fluid step of 2.5e-4 s), and then with one knob changed at a time. The reference is run a second time from a pile settled with
another seed: the flow over a pile is chaotic, and that second run's difference is the scatter
each error is set beside. For every variant: the wall time, and the error against the reference
in the dune's centroid displacement C_x(t), its height H(t) and length L(t), the grains it lost,
and the time-mean bed-averaged grain flux. Writes DIR/tradeoff.json, DIR/tradeoff.csv and
DIR/tradeoff.png (run time against error, one point per variant, the Pareto front marked) and
prints the JSON's one-line form last. docs/benchmarks.md ("Run time against error") holds the
measured table.
"""
import argparse
import concurrent.futures
import csv
import json
import math
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENE = os.path.join(ROOT, "cases", "quickstart.toml")
PILE_SCENE = os.path.join(ROOT, "cases", "quickstart_pile.toml")
# The reference: fine in the DEM step (0.1 Rayleigh times; the scene's is 0.2) and in the fluid
# step (2.5e-4 s, the scene's own: a fluid step of 1e-3 s, the scene's before 2026-12-16, moved
# C_x by a quarter; docs/benchmarks.md, "Run time against error").
REFERENCE = ["grains.dt_fraction=0.1", "run.dt=2.5e-4"]

# name: (knob, the --set options applied over the reference's, what it is)
VARIANTS = {
    "dt_0.2": ("DEM step", ["grains.dt_fraction=0.2"], "the quickstart as shipped"),
    "dt_0.3": ("DEM step", ["grains.dt_fraction=0.3"], ""),
    "dt_0.4": ("DEM step", ["grains.dt_fraction=0.4", "grains.allow_large_dt=true"], ""),
    "E_x0.2": ("Young's modulus", ["grains.young_modulus=1e6"], "softer: a longer DEM step"),
    "E_x5": ("Young's modulus", ["grains.young_modulus=2.5e7"], "stiffer: a shorter DEM step"),
    "float_springs": ("history precision", ["grains.history_precision=float"], ""),
    # The fluid step is the cap run.dt (the CFL number stays below 0.5 up to 1e-3 s and reaches
    # about 0.9 at 2e-3 s, which fluid.cfl = 1 lets through).
    "fluid_dt_5e-4": ("fluid step", ["run.dt=5e-4"], ""),
    "fluid_dt_1e-3": ("fluid step", ["run.dt=1e-3"], ""),
    "fluid_dt_2e-3": ("fluid step", ["run.dt=2e-3", "fluid.cfl=1.0"], ""),
    "grid_coarse_1.5": ("fluid grid", ["fluid.nx=53", "fluid.ny=16", "fluid.nz=21"],
                        "1.5x coarser in each direction"),
    "filter_1.5": ("filter width", ["coupling.filter_half_width=1.5"], "the scene's: 2"),
    "filter_3.0": ("filter width", ["coupling.filter_half_width=3.0"], ""),
    "dt_0.2_E_x0.2": ("DEM step and Young's modulus",
                      ["grains.dt_fraction=0.2", "grains.young_modulus=1e6"], ""),
    "scene_before": ("DEM and fluid step", ["grains.dt_fraction=0.2", "run.dt=1e-3"],
                     "the quickstart before 2026-12-16"),
    "sleep": ("sleeping grains", ["grains.sleep=true"], "the rule's defaults"),
    "dt_0.2_sleep": ("DEM step and sleeping grains",
                     ["grains.dt_fraction=0.2", "grains.sleep=true"], ""),
    "dt_0.2_sleep_wake_0.1": ("DEM step and sleeping grains",
                              ["grains.dt_fraction=0.2", "grains.sleep=true",
                               "grains.wake_force=0.1"], "woken by smaller force changes"),
}


def run(command, log):
    with open(log, "w") as f:
        r = subprocess.run(command, stdout=f, stderr=subprocess.STDOUT)
    if r.returncode != 0:
        raise SystemExit(f"tradeoff: '{' '.join(command)}' exited {r.returncode} (see {log})")


def pile(binary, out, seed, pile_sets, overwrite):
    """The settled pile for `seed` and the pile scene's overrides (reused when its run finished:
    the directory's name holds both)."""
    name = "_".join([f"seed_{seed}"] + [re.sub(r"[^A-Za-z0-9.]+", "-", s) for s in pile_sets])
    directory = os.path.join(out, "piles", name)
    state = os.path.join(directory, "grains_final.csv")
    if not finished(directory) or overwrite:
        os.makedirs(os.path.dirname(directory), exist_ok=True)
        command = [binary, "run", PILE_SCENE, "--out", directory, "--overwrite", "--set",
                   f"grains.seed={seed}"]
        for s in pile_sets:
            command += ["--set", s]
        run(command, directory + ".log")
    return state


def finished(directory):
    try:
        with open(os.path.join(directory, "summary.json")) as f:
            return json.load(f)["status"] == "ok"
    except (OSError, ValueError, KeyError):
        return False


def dune_command(binary, out, name, state, sets, end_time):
    command = [binary, "run", SCENE, "--out", os.path.join(out, "runs", name), "--overwrite",
               "--set", f"grains.initial_state={state}", "--set", f"run.end_time={end_time}",
               "--set", "output.snapshot_every=0"]
    for s in sets:
        command += ["--set", s]
    return command


def dune_run(command, reuse):
    """Runs one variant (or, with `reuse`, takes a finished run of the same command); a run that
    stops with an error is a result too: its error line."""
    directory = command[command.index("--out") + 1]
    os.makedirs(os.path.dirname(directory), exist_ok=True)
    recorded = directory + ".command"
    same = False
    if reuse and os.path.exists(recorded):
        with open(recorded) as f:
            same = json.load(f) == command
    if not (same and finished(directory)):
        with open(directory + ".log", "w") as log:
            subprocess.run(command, stdout=log, stderr=subprocess.STDOUT)
        with open(recorded, "w") as f:
            json.dump(command, f)
    if not finished(directory):
        with open(directory + ".log") as f:
            errors = [line.strip() for line in f if "error:" in line]
        return {"failed": errors[-1] if errors else "no summary.json"}
    return measures(directory)


def measures(directory):
    """The dune's series (the run has one dune) and the run's wall time and flux."""
    with open(os.path.join(directory, "summary.json")) as f:
        summary = json.load(f)
    series = {"t": [], "cx": [], "h": [], "l": []}
    lost = 0
    with open(os.path.join(directory, "dunes.csv")) as f:
        for row in csv.DictReader(f):
            if row["dune"] != "dune":  # the scene's one dune (a split-off patch has another name)
                continue
            series["t"].append(float(row["time_s"]))
            series["cx"].append(float(row["displacement_x_m"]))
            series["h"].append(float(row["height_m"]))
            series["l"].append(float(row["length_m"]))
            lost = int(row["lost_at_outlet"]) + int(row["lost_to_other_dunes"])
    flux = []
    if len(series["t"]) < 2:
        raise SystemExit(f"tradeoff: {directory}/dunes.csv has fewer than two rows of the dune")
    with open(os.path.join(directory, "timeseries.csv")) as f:
        for row in csv.DictReader(f):
            flux.append(float(row["bed_averaged_flux_m2_s"]))
    return {"wall_s": summary["wall_s"], "series": series, "lost": lost,
            "mean_flux_m2_s": sum(flux) / len(flux)}


def interpolate(t, ts, values):
    """values(t) by linear interpolation on ts (ascending), clamped at the ends."""
    if t <= ts[0]:
        return values[0]
    for k in range(1, len(ts)):
        if t <= ts[k]:
            w = (t - ts[k - 1]) / (ts[k] - ts[k - 1])
            return values[k - 1] + w * (values[k] - values[k - 1])
    return values[-1]


def errors(run, reference):
    """Relative errors against the reference: C_x(t) as the RMS difference over the reference's
    rows divided by its final |C_x|; H(t) and L(t) as RMS differences divided by their means; the
    grains lost and the mean flux as relative differences (the lost grains against at least 1)."""
    ref, s = reference["series"], run["series"]
    result = {}
    for key, scale in (("cx", abs(ref["cx"][-1])),
                       ("h", sum(ref["h"]) / len(ref["h"])),
                       ("l", sum(ref["l"]) / len(ref["l"]))):
        squares = [(interpolate(t, s["t"], s[key]) - v) ** 2 for t, v in zip(ref["t"], ref[key])]
        result[key] = math.sqrt(sum(squares) / len(squares)) / scale
    result["lost"] = abs(run["lost"] - reference["lost"]) / max(reference["lost"], 1)
    result["flux"] = abs(run["mean_flux_m2_s"] / reference["mean_flux_m2_s"] - 1)
    result["worst"] = max(result.values())
    return result


def pareto(points):
    """Indices of the points no other point beats in both wall time and worst error."""
    front = []
    for i, (ti, ei) in enumerate(points):
        if not any((tj <= ti and ej <= ei) and (tj < ti or ej < ei)
                   for j, (tj, ej) in enumerate(points) if j != i):
            front.append(i)
    return front


def plot(rows, scatter, reference_wall_s, reference_lost, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    labels = {"cx": "C_x(t)", "h": "H(t)", "l": "L(t)", "lost": "grains lost",
              "flux": "mean grain flux", "worst": "worst of the five"}
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5))
    front = set(pareto([(r["wall_s"], r["errors"]["worst"]) for r in rows]))
    for ax, key in zip(axes.flat, labels):
        if all(r["errors"][key] == 0 for r in rows) and scatter[key] == 0:
            ax.text(0.5, 0.5, f"the same in every run\n(reference: {reference_lost})",
                    ha="center", va="center", transform=ax.transAxes)
            ax.set_title(labels[key])
            ax.set_xticks([])
            ax.set_yticks([])
            continue
        for k, r in enumerate(rows):
            marked = key == "worst" and k in front
            ax.plot(r["wall_s"], max(r["errors"][key], 1e-6), "o",
                    color="C3" if marked else "C0", ms=7 if marked else 5)
            ax.annotate(r["name"], (r["wall_s"], max(r["errors"][key], 1e-6)), fontsize=7,
                        xytext=(3, 3), textcoords="offset points")
        ax.axhline(max(scatter[key], 1e-6), color="0.4", ls="--", lw=1,
                   label="reference's own scatter (other pile seed)")
        ax.axvline(reference_wall_s, color="0.6", ls=":", lw=1, label="reference's wall time")
        if key == "worst":
            ordered = sorted(front, key=lambda k: rows[k]["wall_s"])
            ax.plot([rows[k]["wall_s"] for k in ordered],
                    [max(rows[k]["errors"]["worst"], 1e-6) for k in ordered], "-", color="C3",
                    lw=1, label="Pareto front")
        ax.set_yscale("log")
        ax.set_xlabel("wall time (s)")
        ax.set_ylabel(f"relative error in {labels[key]}")
        ax.set_title(labels[key])
        ax.grid(True, which="both", alpha=0.3)
    handles, names = axes.flat[-1].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=3, fontsize=9)
    fig.suptitle("quickstart, " + f"{rows[0]['end_time_s']:g} s: run time against error, one knob "
                 "at a time (reference: DEM step 0.1 t_R, fluid step 2.5e-4 s)")
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    fig.savefig(path, dpi=110)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--build", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--end-time", type=float, default=3.0,
                        help="simulated seconds of each dune run (the quickstart's 3 s)")
    parser.add_argument("--variants", nargs="*", default=list(VARIANTS),
                        help=f"which variants (default all: {' '.join(VARIANTS)})")
    parser.add_argument("--jobs", type=int, default=1,
                        help="runs at a time (more than one shares the cores: the wall times then "
                             "compare only within the same run)")
    parser.add_argument("--pile-set", nargs="*", default=[], metavar="KEY=VALUE",
                        help="overrides of the pile scene (a smaller pile for a smoke test)")
    parser.add_argument("--reuse", action="store_true",
                        help="take the finished runs in DIR whose command is the same instead of "
                             "running them again (to redraw or add variants)")
    parser.add_argument("--overwrite-piles", action="store_true",
                        help="settle the piles again even when finished ones are there")
    args = parser.parse_args()
    unknown = [v for v in args.variants if v not in VARIANTS]
    if unknown:
        print(f"tradeoff: unknown variant {unknown[0]} (known: {' '.join(VARIANTS)})",
              file=sys.stderr)
        return 2
    if not args.end_time > 0 or args.jobs < 1:
        print("tradeoff: --end-time must be > 0 and --jobs >= 1", file=sys.stderr)
        return 2
    binary = os.path.abspath(os.path.join(args.build, "bin", "barchan"))
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    piles = {seed: pile(binary, out, seed, args.pile_set, args.overwrite_piles) for seed in (1, 2)}

    jobs = {"reference": (piles[1], REFERENCE), "reference_seed_2": (piles[2], REFERENCE)}
    jobs.update({name: (piles[1], REFERENCE + VARIANTS[name][1]) for name in args.variants})
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futures = {name: pool.submit(dune_run, dune_command(binary, out, name, state, sets,
                                                            args.end_time), args.reuse)
                   for name, (state, sets) in jobs.items()}
        results = {name: f.result() for name, f in futures.items()}

    for name in ("reference", "reference_seed_2"):
        if "failed" in results[name]:
            raise SystemExit(f"tradeoff: the {name} run failed: {results[name]['failed']}")
    reference = results["reference"]
    scatter = errors(results["reference_seed_2"], reference)
    rows, failed = [], []
    for name in ["reference_seed_2"] + args.variants:
        knob, sets, note = (("pile seed", ["grains.seed=2 (pile)"], "the scatter")
                            if name == "reference_seed_2" else VARIANTS[name])
        if "failed" in results[name]:
            failed.append({"name": name, "knob": knob, "sets": sets,
                           "error": results[name]["failed"]})
            continue
        e = errors(results[name], reference)
        rows.append({"name": name, "knob": knob, "sets": sets, "note": note,
                     "end_time_s": args.end_time,
                     "wall_s": results[name]["wall_s"],
                     "speedup": reference["wall_s"] / results[name]["wall_s"], "errors": e,
                     "within_scatter": all(e[k] <= scatter[k] for k in scatter if k != "worst")})
    result = {"bench": "tradeoff", "scene": "quickstart", "end_time_s": args.end_time,
              "reference": {"sets": REFERENCE, "wall_s": reference["wall_s"],
                            "final_cx_m": reference["series"]["cx"][-1],
                            "lost": reference["lost"],
                            "mean_flux_m2_s": reference["mean_flux_m2_s"]},
              "scatter": scatter, "variants": rows, "failed": failed}
    with open(os.path.join(out, "tradeoff.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["variant", "knob", "wall_s", "speedup", "error_cx", "error_h", "error_l",
                    "error_lost", "error_flux", "worst", "within_scatter"])
        for r in rows:
            e = r["errors"]
            w.writerow([r["name"], r["knob"], r["wall_s"], r["speedup"], e["cx"], e["h"], e["l"],
                        e["lost"], e["flux"], e["worst"], r["within_scatter"]])
    plot(rows, scatter, reference["wall_s"], reference["lost"], os.path.join(out, "tradeoff.png"))
    with open(os.path.join(out, "tradeoff.json"), "w") as f:
        json.dump(result, f, indent=1)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
