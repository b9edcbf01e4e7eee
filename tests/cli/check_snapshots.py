#!/usr/bin/python3
"""Independent check of barchan's HDF5/XDMF snapshots (core/output/snapshots.hpp), read with h5py and
xml.etree only: run as /usr/bin/python3 tests/cli/check_snapshots.py RUN_DIR [RUN_DIR ...].

For each run directory (a finished `barchan run` with output.snapshot_every > 0 and
output.timeseries_every = 1) it checks, against the run's own other outputs (scene.toml,
summary.json, timeseries.csv, grains_final.csv, fluid_final.field):
  - the XDMF files: every DataItem names an existing dataset with the stated Dimensions and
    NumberType/Precision, topology and geometry sizes agree, attributes fit their centring, times
    increase and equal the files' time attributes, and every snapshot file is referenced;
  - the snapshot times: t = 0, the first step at or past each multiple of snapshot_every, the end;
  - the grains: datasets, dtypes and units, unique ids, radii within the scene's diameter range,
    positions inside the box, the count of timeseries.csv, the resultant force m_p a against
    the applied force (their ratio set by the virtual mass), and the last snapshot equal to
    grains_final.csv;
  - the fluid: node coordinates, [k][j][i] arrays, the volume-mean u equal to timeseries.csv's bulk
    velocity, the fluid fraction (1 without coupling; in (0, 1] with it, its solid part holding
    exactly the grains' volume), and the last snapshot's u, v, w equal to the face averages of
    fluid_final.field.
Prints one line per run directory; exits 1 with the first failure."""

import csv
import json
import math
import sys
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np

NUMBER_TYPES = {("Float", "8"): np.float64, ("Int", "8"): np.int64, ("Int", "4"): np.int32,
                ("UChar", "1"): np.uint8}
GRAIN_DATASETS = {"position": (np.float64, 3, "m"), "velocity": (np.float64, 3, "m/s"),
                  "angular_velocity": (np.float64, 3, "rad/s"), "force": (np.float64, 3, "N"),
                  "applied_force": (np.float64, 3, "N"),
                  "radius": (np.float64, 0, "m"), "id": (np.int64, 0, ""),
                  "tag": (np.int32, 0, ""), "fixed": (np.uint8, 0, ""),
                  "vertices": (np.int64, 0, "")}
FLUID_FIELDS = {"u": "m/s", "v": "m/s", "w": "m/s", "p": "Pa", "fluid_fraction": "1",
                "nu_sgs": "m^2/s"}


class CheckFailed(Exception):
    pass


def require(condition, message):
    if not condition:
        raise CheckFailed(message)


def text_attribute(obj, name):
    value = obj.attrs[name]
    return value.decode() if isinstance(value, bytes) else str(value)


def read_timeseries(run):
    with open(run / "timeseries.csv") as f:
        rows = list(csv.DictReader(f))
    require(rows, "timeseries.csv has no rows")
    return rows


def expected_times(every, step_times, end_time):
    """t = 0, the first step time at or past each multiple of `every`, and the end."""
    times, mark = [0.0], 1
    for t in step_times:
        if t >= mark * every * (1 - 1e-12):
            times.append(t)
            mark = max(mark + 1, math.floor(t / every + 1e-9) + 1)
    if times[-1] != end_time:
        times.append(end_time)
    return times


def check_xdmf(path, kind):
    """Parses one series; returns [(index, time, h5 file path)] in order."""
    root = ET.parse(path).getroot()
    require(root.tag == "Xdmf", f"{path}: root element is {root.tag}, not Xdmf")
    collection = root.find("Domain/Grid")
    require(collection is not None and collection.get("GridType") == "Collection" and
            collection.get("CollectionType") == "Temporal", f"{path}: no temporal collection")
    series = []
    for grid in collection.findall("Grid"):
        name = grid.get("Name")
        time = float(grid.find("Time").get("Value"))
        files = set()
        shapes = {}
        for item in grid.iter("DataItem"):
            require(item.get("Format") == "HDF", f"{path}: {name}: a DataItem that is not HDF")
            file_name, dataset = item.text.strip().split(":", 1)
            h5_path = path.parent / file_name
            require(h5_path.is_file(), f"{path}: {name} references missing {file_name}")
            dims = tuple(int(d) for d in item.get("Dimensions").split())
            dtype = NUMBER_TYPES[(item.get("NumberType"), item.get("Precision"))]
            with h5py.File(h5_path, "r") as h5:
                require(dataset in h5, f"{path}: {name}: {file_name} has no dataset {dataset}")
                require(h5[dataset].shape == dims,
                        f"{path}: {name}: {dataset} is {h5[dataset].shape}, the XDMF says {dims}")
                require(h5[dataset].dtype == dtype,
                        f"{path}: {name}: {dataset} is {h5[dataset].dtype}, the XDMF says {dtype}")
                require(float(h5.attrs["time"]) == time,
                        f"{path}: {name}: Time {time} but {file_name} says {h5.attrs['time']}")
                require(f"{kind}_{int(h5.attrs['snapshot']):06d}" == name,
                        f"{path}: grid {name} points at snapshot {h5.attrs['snapshot']}")
            files.add(h5_path)
            shapes[dataset.lstrip("/")] = dims
        require(len(files) == 1, f"{path}: {name} spans {len(files)} files")
        topology, geometry = grid.find("Topology"), grid.find("Geometry")
        if kind == "grains":
            n = int(topology.get("NumberOfElements"))
            require(topology.get("TopologyType") == "Polyvertex" and
                    topology.get("NodesPerElement") == "1", f"{path}: {name}: not Polyvertex")
            require(geometry.get("GeometryType") == "XYZ" and shapes["position"] == (n, 3),
                    f"{path}: {name}: geometry {shapes['position']} for {n} points")
            with h5py.File(next(iter(files)), "r") as h5:
                require(np.array_equal(h5["vertices"][()], np.arange(n)),
                        f"{path}: {name}: Polyvertex connectivity is not 0..N-1")
            for attribute in grid.findall("Attribute"):
                dims = shapes[attribute.get("Name")]
                require(attribute.get("Center") == "Node" and dims[0] == n and
                        (len(dims) == 2) == (attribute.get("AttributeType") == "Vector"),
                        f"{path}: {name}: attribute {attribute.get('Name')} does not fit "
                        "the points")
        else:
            nodes = tuple(int(d) for d in topology.get("Dimensions").split())
            require(topology.get("TopologyType") == "3DRectMesh" and len(nodes) == 3,
                    f"{path}: {name}: not a 3DRectMesh")
            require(geometry.get("GeometryType") == "VXVYVZ", f"{path}: {name}: not VXVYVZ")
            axes = [shapes[a][0] for a in ("x_nodes", "y_nodes", "z_nodes")]
            require(nodes == (axes[2], axes[1], axes[0]),
                    f"{path}: {name}: topology {nodes} against VX, VY, VZ of {axes} "
                    "(slowest first)")
            cells = tuple(d - 1 for d in nodes)
            for attribute in grid.findall("Attribute"):
                require(attribute.get("Center") == "Cell" and
                        shapes[attribute.get("Name")] == cells,
                        f"{path}: {name}: attribute {attribute.get('Name')} is not on the "
                        f"{cells} cells")
        series.append((int(name.split("_")[1]), time, next(iter(files))))
    times = [t for _, t, _ in series]
    require(all(a < b for a, b in zip(times, times[1:])), f"{path}: times do not increase: {times}")
    require([i for i, _, _ in series] == list(range(len(series))), f"{path}: snapshots not 0..N-1")
    return series


def check_units(h5, name, unit):
    require(text_attribute(h5[name], "unit") == unit,
            f"{h5.filename}: {name} has unit '{text_attribute(h5[name], 'unit')}', "
            f"expected '{unit}'")
    require(text_attribute(h5[name], "description"), f"{h5.filename}: {name} has no description")


def read_grains_final(run):
    with open(run / "grains_final.csv") as f:
        rows = list(csv.DictReader(f))
    columns = {key: np.array([float(r[key]) for r in rows]) for key in rows[0]} if rows else {}
    return columns


def check_grains(run, scene, series, steps):
    box = np.array([scene["domain"][a] for a in ("lx", "ly", "lz")])
    r_min, r_max = scene["grains"]["diameter_min"] / 2, scene["grains"]["diameter_max"] / 2
    volumes = []
    for index, time, path in series:
        with h5py.File(path, "r") as h5:
            require(text_attribute(h5, "format") == "barchan grains snapshot 1", f"{path}: format")
            require(text_attribute(h5, "time_unit") == "s", f"{path}: time unit")
            n = h5["id"].shape[0]
            for name, (dtype, columns, unit) in GRAIN_DATASETS.items():
                require(h5[name].dtype == dtype, f"{path}: {name} is {h5[name].dtype}")
                require(h5[name].shape == ((n, 3) if columns else (n,)),
                        f"{path}: {name} has shape {h5[name].shape} for {n} grains")
                check_units(h5, name, unit)
            ids, x, r = h5["id"][()], h5["position"][()], h5["radius"][()]
            require(len(np.unique(ids)) == n, f"{path}: grain ids are not unique")
            require(np.all((r >= r_min) & (r <= r_max)),
                    f"{path}: radii {r.min()}..{r.max()} outside [{r_min}, {r_max}]")
            require(np.all((x >= 0) & (x <= box)),
                    f"{path}: a grain centre is outside the box {box}")
            require(np.all(np.isfinite(h5["force"][()])), f"{path}: non-finite forces")
            # The resultant m_p a against the applied forces: m_p / (m_p + C_vm rho_f V) =
            # rho_p / (rho_p + C_vm rho_f) with the coupling's virtual mass, 1 without it; a
            # fixed grain's is the applied force.
            coupling = scene.get("coupling", {})
            share = 1.0
            if coupling.get("enabled", False) and coupling.get("virtual_mass", False):
                rho_p, rho_f = scene["grains"]["density"], scene["fluid"]["density"]
                share = rho_p / (rho_p + coupling["added_mass_coefficient"] * rho_f)
            moving = h5["fixed"][()] == 0
            applied, resultant = h5["applied_force"][()], h5["force"][()]
            require(np.allclose(resultant[moving], share * applied[moving], rtol=1e-12, atol=0),
                    f"{path}: force is not {share:.6g} x applied_force for moving grains")
            require(np.array_equal(resultant[~moving], applied[~moving]),
                    f"{path}: a fixed grain's force is not its applied force")
            step = int(h5.attrs["step"])
            if step > 0:
                require(int(float(steps[step]["grains"])) == n,
                        f"{path}: {n} grains, timeseries.csv says {steps[step]['grains']} "
                        f"at step {step}")
            volumes.append(float(np.sum(4 / 3 * np.pi * r**3)))
    final = read_grains_final(run)
    with h5py.File(series[-1][2], "r") as h5:
        order = np.argsort(h5["id"][()])
        require(np.array_equal(h5["id"][()][order], np.sort(final["id"]).astype(np.int64)),
                f"{series[-1][2]}: ids differ from grains_final.csv")
        by_id = np.argsort(final["id"])
        for dataset, columns in (("position", ("x", "y", "z")), ("velocity", ("vx", "vy", "vz")),
                                 ("angular_velocity", ("wx", "wy", "wz"))):
            expected = np.stack([final[c][by_id] for c in columns], axis=1)
            require(np.array_equal(h5[dataset][()][order], expected),
                    f"{series[-1][2]}: {dataset} differs from grains_final.csv")
        for dataset in ("radius", "tag", "fixed"):
            require(np.array_equal(h5[dataset][()][order], final[dataset][by_id]),
                    f"{series[-1][2]}: {dataset} differs from grains_final.csv")
    return volumes


def read_fluid_field(path):
    """fluid_final.field (core/fluid/fluid_field.hpp): u, v, w interior faces as [i][j][k]."""
    data = path.read_bytes()
    require(data[:16] == b"BARCHAN-FLUID-1\n", f"{path}: not a fluid field")
    nx, ny, nz = np.frombuffer(data, np.int64, 3, 16)
    values = np.frombuffer(data, np.float64, offset=40)
    y_faces = values[4:4 + ny + 1]
    rest = values[4 + ny + 1:]
    cells, v_size = nx * ny * nz, nx * (ny + 1) * nz
    require(rest.size == 2 * cells + v_size, f"{path}: unexpected size")
    u = rest[:cells].reshape(nx, ny, nz)
    v = rest[cells:cells + v_size].reshape(nx, ny + 1, nz)
    w = rest[cells + v_size:].reshape(nx, ny, nz)
    return y_faces, u, v, w


def check_fluid(run, scene, series, steps, grain_volumes):
    lx, ly, lz = (scene["domain"][a] for a in ("lx", "ly", "lz"))
    nx, ny, nz = (scene["fluid"][a] for a in ("nx", "ny", "nz"))
    coupled = scene.get("coupling", {}).get("enabled", False)
    y_faces, u_faces, v_faces, w_faces = read_fluid_field(run / "fluid_final.field")
    cell_volume = (lx / nx) * (lz / nz) * np.diff(y_faces)[np.newaxis, :, np.newaxis]  # any layout
    for position, (index, time, path) in enumerate(series):
        with h5py.File(path, "r") as h5:
            require(text_attribute(h5, "format") == "barchan fluid snapshot 1", f"{path}: format")
            require(np.allclose(h5["x_nodes"][()], np.linspace(0, lx, nx + 1), rtol=0, atol=1e-15),
                    f"{path}: x_nodes")
            require(np.allclose(h5["z_nodes"][()], np.linspace(0, lz, nz + 1), rtol=0, atol=1e-15),
                    f"{path}: z_nodes")
            require(np.array_equal(h5["y_nodes"][()], y_faces),
                    f"{path}: y_nodes differ from the field's")
            for name in ("x_nodes", "y_nodes", "z_nodes"):
                check_units(h5, name, "m")
            for name, unit in FLUID_FIELDS.items():
                require(h5[name].shape == (nz, ny, nx) and h5[name].dtype == np.float64,
                        f"{path}: {name} is {h5[name].shape} {h5[name].dtype}, "
                        f"not ({nz}, {ny}, {nx}) float64")
                require(np.all(np.isfinite(h5[name][()])), f"{path}: {name} is not finite")
                check_units(h5, name, unit)
            require(np.all(h5["nu_sgs"][()] >= 0), f"{path}: negative subgrid viscosity")
            step = int(h5.attrs["step"])
            # The volume mean of u is the bulk velocity (centres average the faces, periodic in x).
            u = h5["u"][()]
            bulk = float(np.sum(u * cell_volume) / (lx * ly * lz))
            if step > 0:
                expected = float(steps[step]["bulk_velocity"])
                require(abs(bulk - expected) <= 1e-12 * abs(expected),
                        f"{path}: volume-mean u {bulk} against timeseries' bulk velocity "
                        f"{expected}")
            fraction = h5["fluid_fraction"][()]
            if not coupled:
                require(np.all(fraction == 1), f"{path}: fluid_fraction is not 1 without coupling")
            else:
                require(np.all((fraction > 0) & (fraction <= 1)),
                        f"{path}: fluid_fraction {fraction.min()}..{fraction.max()} outside (0, 1]")
                solid = float(np.sum((1 - fraction) * cell_volume))
                grains = grain_volumes[position]
                require(abs(solid - grains) <= 1e-10 * grains,
                        f"{path}: the solid fraction holds {solid} m^3, the grains {grains} m^3")
    with h5py.File(series[-1][2], "r") as h5:
        # [i][j][k] faces -> [k][j][i] centres: x and z periodic, v zero on the walls.
        u_c = 0.5 * (np.roll(u_faces, 1, axis=0) + u_faces)
        v_c = 0.5 * (v_faces[:, :-1, :] + v_faces[:, 1:, :])
        w_c = 0.5 * (np.roll(w_faces, 1, axis=2) + w_faces)
        for name, expected in (("u", u_c), ("v", v_c), ("w", w_c)):
            got = h5[name][()]
            scale = max(np.abs(expected).max(), 1e-300)
            require(np.allclose(got, expected.transpose(2, 1, 0), rtol=0, atol=1e-15 * scale),
                    f"{series[-1][2]}: {name} is not the face average of fluid_final.field")


def check_run(run):
    scene = tomllib.loads((run / "scene.toml").read_text())
    summary = json.loads((run / "summary.json").read_text())
    require(summary["status"] in ("ok", "interrupted"), f"{run}: status {summary['status']}")
    rows = read_timeseries(run)
    steps = {int(float(r["step"])): r for r in rows}
    require(sorted(steps) == list(range(1, len(rows) + 1)),
            f"{run}: timeseries.csv must have a row per step (output.timeseries_every = 1)")
    snapshots = run / "snapshots"
    times = expected_times(scene["output"]["snapshot_every"], [float(r["time"]) for r in rows],
                           summary["sim_time"])
    has_grains = scene["grains"]["enabled"]
    has_fluid = scene["fluid"]["enabled"]
    require((snapshots / "grains.xmf").exists() == has_grains, f"{run}: grains.xmf iff [grains]")
    require((snapshots / "fluid.xmf").exists() == has_fluid, f"{run}: fluid.xmf iff [fluid]")
    require(not list(snapshots.glob("*.tmp")), f"{run}: temporary files left in snapshots/")
    referenced = set()
    report = []
    grain_volumes = None
    for kind, present in (("grains", has_grains), ("fluid", has_fluid)):
        if not present:
            continue
        series = check_xdmf(snapshots / f"{kind}.xmf", kind)
        require([t for _, t, _ in series] == times,
                f"{run}: {kind} snapshots at {[t for _, t, _ in series]}, expected {times}")
        referenced |= {p for _, _, p in series}
        if kind == "grains":
            grain_volumes = check_grains(run, scene, series, steps)
        else:
            check_fluid(run, scene, series, steps, grain_volumes)
        report.append(f"{len(series)} {kind}")
    require(set(snapshots.glob("*.h5")) == referenced, f"{run}: .h5 files the XDMF does not name")
    print(f"{run}: ok: {', '.join(report)} snapshots at t = {times}")


def main(argv):
    if len(argv) < 2:
        print(__doc__)
        return 2
    try:
        for run in argv[1:]:
            check_run(Path(run))
    except (CheckFailed, KeyError, OSError) as e:
        print(f"check_snapshots: FAILED: {e}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
