#!/usr/bin/python3
"""The stability map (`scripts/bench stability`): where each time-stepping scheme breaks, against
its theoretical limit, and whether a run that breaks ends cleanly.

Every case is a `barchan run` of a scene this script writes, with its initial state (a stored fluid
field, a grain state file) built here, under a wall-time limit. Maps:

- fluid: the fastest grid mode (four cells in x) carried by a uniform flow between free-slip walls,
  at CFL 1.0 to 2.5 (`fluid.allow_large_cfl`): growth per step against RK3's |R(i c)|, the limit
  where it crosses 1 against sqrt(3); and the mode run on at CFL 2.5, to see how that ends
  ("silent": it ended without an error with the inviscid flow's energy changed by over 1 %);
- dem_step: two grains colliding head-on at 0.1, 1 and 3 m/s with the DEM step at 0.2 to 1.0 of
  the Rayleigh time (`grains.allow_large_dt`): the restitution against the configured one, the
  Hertz peak overlap against the overlap guard, and the Verlet limit 2 / omega at that overlap;
- overlap: two grains placed overlapping by 3 % (under the guard) and by 20 % of a diameter;
- fired: a grain fired down into a settled bed at 10, 30 and 100 times the settling speed in water;
- drag_exchange: a uniform flow through a bed of fixed grains with the explicit drag, at drag
  numbers 0.5 to 2.5 (`coupling.allow_large_drag_number`): growth per step against the root of the
  lagged exchange's recurrence, the limit where it crosses 1 against 2, in a loose bed (both
  formulations) and a dense one volume-averaged; a bed too dense for any explicit step and a DEM
  step longer than the exchange's cap, both refused as the run starts; and a drag number of 3 run
  on (full form only).

For every run: it ends (the wall-time limit), and outputs no non-finite number (every CSV,
summary.json). A run that fails must exit 1 with one stderr line naming the step, must have
summary.json status "error", and must have written a checkpoint before the failing step (the
scenes checkpoint every few output steps). `--quick` runs a subset (what scripts/test runs).
Writes DIR/stability.json and prints its one-line form last. docs/benchmarks.md ("Stability map")
holds the measured tables.
"""
import argparse
import csv
import glob
import json
import math
import os
import re
import shutil
import struct
import subprocess
import sys
import time

WALL_LIMIT_S = 120  # no case here needs more than a few seconds


def run_case(binary, directory, scene, files=None, sets=()):
    """Runs one scene in a fresh directory; returns what the clean-failure checks need."""
    shutil.rmtree(directory, ignore_errors=True)
    os.makedirs(directory)
    with open(os.path.join(directory, "scene.toml"), "w") as f:
        f.write(scene)
    for name, data in (files or {}).items():
        with open(os.path.join(directory, name), "wb" if isinstance(data, bytes) else "w") as f:
            f.write(data)
    command = [binary, "run", "scene.toml", "--out", "out"]
    for s in sets:
        command += ["--set", s]
    start = time.monotonic()
    try:
        r = subprocess.run(command, cwd=directory, capture_output=True, text=True,
                           timeout=WALL_LIMIT_S)
    except subprocess.TimeoutExpired:
        return {"hung": True, "wall_s": WALL_LIMIT_S, "clean": False,
                "problems": [f"ran past the wall-time limit of {WALL_LIMIT_S} s"]}
    out = os.path.join(directory, "out")
    result = {"exit_code": r.returncode, "wall_s": time.monotonic() - start, "hung": False,
              "stderr": r.stderr.strip()}
    problems = []
    summary = {}
    if os.path.exists(os.path.join(out, "summary.json")):
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)  # Python reads NaN and Infinity: checked below
    result["status"] = summary.get("status")
    result["steps"] = summary.get("steps")
    if not finite_json(summary):
        problems.append("summary.json holds a non-finite number")
    for path in glob.glob(os.path.join(out, "*.csv")):
        bad = non_finite_cell(path)
        if bad:
            problems.append(f"{os.path.basename(path)} holds '{bad}'")
    if r.returncode not in (0, 1):
        problems.append(f"exit code {r.returncode}")
    if r.returncode == 1:
        lines = r.stderr.strip().splitlines()
        failed_at = re.search(r"\bstep (\d+)", r.stderr)
        if len(lines) != 1:
            problems.append(f"{len(lines)} stderr lines, expected 1")
        if not failed_at:
            problems.append("the error does not name the step")
        # Failing before the first step (a state refused as the run starts) writes nothing at all;
        # once the output directory exists, the summary must say "error".
        result["wrote_nothing"] = not os.path.exists(out)
        if not result["wrote_nothing"] and result["status"] != "error":
            problems.append(f"summary status {result['status']!r}, expected 'error'")
        checkpoints = []
        if os.path.exists(os.path.join(out, "log.txt")):
            with open(os.path.join(out, "log.txt")) as f:
                checkpoints = [int(m) for m in re.findall(r"checkpoint at step (\d+)", f.read())]
        # The error names the step of the scheme that failed (a DEM step, or a fluid step);
        # summary.json's steps are the run's steps completed before it. The scenes here checkpoint
        # every 2 run steps, and every failure comes after at least that.
        result["failed_at_step"] = int(failed_at.group(1)) if failed_at else None
        result["last_checkpoint_step"] = max(checkpoints) if checkpoints else None
        completed = result["steps"] or 0
        if completed >= 2:
            if not checkpoints or not os.path.exists(os.path.join(out, "checkpoint.bin")):
                problems.append("no checkpoint before the failure")
            elif max(checkpoints) > completed:
                problems.append("the last checkpoint is not before the failing step")
    result["problems"] = problems
    result["clean"] = not problems
    return result


def finite_json(value):
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, dict):
        return all(finite_json(v) for v in value.values())
    if isinstance(value, list):
        return all(finite_json(v) for v in value)
    return True


def non_finite_cell(path):
    with open(path) as f:
        for row in csv.reader(f):
            for cell in row:
                if cell.strip().lower() in ("nan", "-nan", "inf", "-inf", "+inf", "infinity"):
                    return cell
    return None


# --- fluid: the fastest grid mode -------------------------------------------------------------

FLUID_GRID = (16, 2, 2)
FLUID_BOX = (0.016, 0.002, 0.004)  # dx = 1 mm
FLUID_U = 0.1  # m/s


def mode_field(amplitude):
    """A stored fluid field (docs/outputs.md layout): uniform u, and w = A sin(pi i / 2 + 0.3)
    along x (four cells per wavelength), divergence free."""
    nx, ny, nz = FLUID_GRID
    lx, ly, lz = FLUID_BOX
    data = b"BARCHAN-FLUID-1\n" + struct.pack("<3q", nx, ny, nz) + struct.pack("<4d", lx, ly, lz, 0)
    data += struct.pack(f"<{ny + 1}d", *[j * ly / ny for j in range(ny + 1)])
    data += struct.pack(f"<{nx * ny * nz}d", *[FLUID_U] * (nx * ny * nz))
    data += struct.pack(f"<{nx * (ny + 1) * nz}d", *[0.0] * (nx * (ny + 1) * nz))
    data += struct.pack(f"<{nx * ny * nz}d", *[amplitude * math.sin(0.5 * math.pi * i + 0.3)
                                                for i in range(nx) for _ in range(ny * nz)])
    return data


def mode_amplitude(path):
    with open(path, "rb") as f:
        data = f.read()
    nx, ny, nz = struct.unpack_from("<3q", data, 16)
    at = 16 + 24 + 32 + 8 * (ny + 1) + 8 * (nx * ny * nz + nx * (ny + 1) * nz)
    return max(abs(w) for w in struct.unpack_from(f"<{nx * ny * nz}d", data, at))


def fluid_scene(cfl, steps):
    nx, ny, nz = FLUID_GRID
    lx, ly, lz = FLUID_BOX
    return f"""[run]
end_time = 1000.0
dt = 1.0
max_steps = {steps}
[domain]
lx = {lx}
ly = {ly}
lz = {lz}
[fluid]
nx = {nx}
ny = {ny}
nz = {nz}
stretching = 0.0
bottom = "free_slip"
top = "free_slip"
subgrid_model = "none"
forcing = "none"
viscosity = 1e-12
initial_field = "mode.field"
cfl = {cfl}
allow_large_cfl = {"true" if cfl > 1.5 else "false"}
[output]
timeseries_every = 10
checkpoint_every_steps = 50
"""


def rk3_growth(c):
    return math.hypot(1 - c * c / 2, c - c ** 3 / 6)


def fluid_map(binary, work, cfls, long_cfl, long_steps):
    rows = []
    amplitude = 1e-14  # linear over the 30 steps even at 2.13 per step
    sample = max(abs(math.sin(0.5 * math.pi * i + 0.3)) for i in range(FLUID_GRID[0]))
    steps = 30
    for c in cfls:
        d = os.path.join(work, f"fluid_cfl_{c}")
        r = run_case(binary, d, fluid_scene(c, steps), {"mode.field": mode_field(amplitude)})
        growth = None
        if r.get("exit_code") == 0:
            growth = (mode_amplitude(os.path.join(d, "out", "fluid_final.field")) /
                      (amplitude * sample)) ** (1 / steps)
        rows.append({"cfl": c, "growth_per_step": growth, "theory": rk3_growth(c), "run": r})
    # The measured limit: where the growth per step crosses 1, interpolated between the rows.
    limit = None
    for a, b in zip(rows, rows[1:]):
        ga, gb = a["growth_per_step"], b["growth_per_step"]
        if ga is not None and gb is not None and ga <= 1 < gb:
            limit = a["cfl"] + (1 - ga) / (gb - ga) * (b["cfl"] - a["cfl"])
    # Past the limit for long: the mode saturates (the adaptive step shrinks as w grows), or fails.
    d = os.path.join(work, f"fluid_long_{long_cfl}")
    amplitude = 1e-8
    long = run_case(binary, d, fluid_scene(long_cfl, long_steps),
                    {"mode.field": mode_field(amplitude)})
    energy = []
    series = os.path.join(d, "out", "timeseries.csv")
    if os.path.exists(series):
        with open(series) as f:
            energy = [float(row["fluid_kinetic_energy"]) for row in csv.DictReader(f)]
    long_result = {"cfl": long_cfl, "steps": long_steps, "run": long}
    if energy:
        # Inviscid and unforced: the exact kinetic energy does not change.
        long_result["kinetic_energy_change"] = energy[-1] / energy[0] - 1
        long_result["silent"] = long.get("exit_code") == 0 and abs(energy[-1] / energy[0] - 1) > 0.01
    return {"rows": rows, "measured_limit": limit, "theory_limit": math.sqrt(3),
            "past_the_limit": long_result}


# --- DEM: head-on impacts, overlapping grains, a fired grain -----------------------------------

E, NU, RHO, RADIUS, RESTITUTION = 5e6, 0.45, 2500.0, 1e-4, 0.5


def hertz(v):
    """Peak overlap, contact time and the Verlet limit 2 / omega at the peak for two equal grains
    meeting at relative speed v (Hertz; docs/physics.md section 2.5): Y* = E / (2 (1 - nu^2)),
    R* = R / 2, m* = m / 2; delta_max = (15 m* v^2 / (16 Y* sqrt(R*)))^(2/5),
    t_c = 2.87 (m*^2 / (R* Y*^2 v))^(1/5); the stiffness dF/d delta = 2 Y* sqrt(R* delta) at
    delta_max gives omega = sqrt(k / m*)."""
    y_star = E / (2 * (1 - NU * NU))
    r_star = RADIUS / 2
    m_star = RHO * 4 / 3 * math.pi * RADIUS ** 3 / 2
    delta = (15 * m_star * v * v / (16 * y_star * math.sqrt(r_star))) ** 0.4
    contact_time = 2.87 * (m_star ** 2 / (r_star * y_star ** 2 * v)) ** 0.2
    omega = math.sqrt(2 * y_star * math.sqrt(r_star * delta) / m_star)
    return delta, contact_time, 2 / omega


def rayleigh_time():
    """Rayleigh time of the grains (docs/physics.md): pi R sqrt(rho / G) / (0.1631 nu + 0.8766)."""
    shear = E / (2 * (1 + NU))
    return math.pi * RADIUS * math.sqrt(RHO / shear) / (0.1631 * NU + 0.8766)


STATE_HEADER = "id,tag,x,y,z,vx,vy,vz,wx,wy,wz,radius,fixed\n"


def grain_row(i, x, y, z, vx=0.0, vy=0.0, radius=RADIUS):
    return f"{i},0,{x!r},{y!r},{z!r},{vx!r},{vy!r},0,0,0,0,{radius!r},0\n"


# The grains' material, in every DEM scene here (hertz() and rayleigh_time() use the same values),
# and the walled box of the DEM scenes.
GRAIN_MATERIAL = f"""density = {RHO}
young_modulus = {E}
poisson_ratio = {NU}
restitution = {RESTITUTION}
friction = 0.6
"""
MATERIAL = GRAIN_MATERIAL + """boundary_x = "wall"
boundary_y = "wall"
boundary_z = "periodic"
"""


def pair_scene(end_time, dt, fraction, gravity=0.0, height=2e-3, top_wall=True):
    """A walled 2 mm box (periodic in z) starting from grains.csv, checkpointing every 2 steps."""
    return f"""[run]
end_time = {end_time!r}
dt = {dt!r}
[domain]
lx = 2e-3
ly = {height!r}
lz = 2e-3
[grains]
{MATERIAL}diameter_min = {2 * RADIUS}  # the Rayleigh time is the grains' own (the smallest in the state)
diameter_mean = {2 * RADIUS}
gravity = {gravity}
top_wall = {"true" if top_wall else "false"}
dt_fraction = {fraction}
allow_large_dt = {"true" if fraction > 0.3 else "false"}
initial_state = "grains.csv"
[output]
timeseries_every = 1
checkpoint_every_steps = 2
"""


def impact(binary, work, v, fraction):
    """Two grains closing at v, meeting after five output steps of four DEM steps each: the
    restitution from their final velocities. run.dt is four DEM steps exactly (a hair under, so
    that the DEM's rounding to whole substeps keeps the fraction asked for)."""
    delta, contact_time, verlet = hertz(v)
    dem_dt = fraction * rayleigh_time()
    dt = 4 * dem_dt * (1 - 1e-12)
    gap = 5 * dt * v
    state = STATE_HEADER + grain_row(0, 1e-3 - RADIUS - gap / 2, 1e-3, 1e-3, vx=v / 2) + \
        grain_row(1, 1e-3 + RADIUS + gap / 2, 1e-3, 1e-3, vx=-v / 2)
    d = os.path.join(work, f"impact_{v}_{fraction}")
    r = run_case(binary, d, pair_scene(5 * dt + 3 * contact_time, dt, fraction),
                 {"grains.csv": state})
    measured = None
    final = os.path.join(d, "out", "grains_final.csv")
    if r.get("exit_code") == 0 and os.path.exists(final):
        with open(final) as f:
            rows = sorted(csv.DictReader(f), key=lambda row: int(row["id"]))
        # equal grains, closing at v: e = (v_1 - v_0) after / v
        measured = (float(rows[1]["vx"]) - float(rows[0]["vx"])) / v
    t_r = rayleigh_time()
    summary = os.path.join(d, "out", "summary.json")
    used = None
    if os.path.exists(summary):
        with open(summary) as f:
            used = json.load(f)["results"]["grains"]["dem_dt_s"] / t_r
    return {"speed_m_s": v, "dt_over_rayleigh": fraction, "dt_over_rayleigh_used": used,
            "restitution": measured,
            "restitution_error": None if measured is None else measured / RESTITUTION - 1,
            "hertz_peak_overlap_over_d": delta / (2 * RADIUS),
            "verlet_limit_over_rayleigh": verlet / t_r, "run": r}


def overlapping(binary, work, overlap):
    """Two grains at rest placed overlapping by `overlap` of a diameter."""
    distance = 2 * RADIUS * (1 - overlap)
    state = STATE_HEADER + grain_row(0, 1e-3 - distance / 2, 1e-3, 1e-3) + \
        grain_row(1, 1e-3 + distance / 2, 1e-3, 1e-3)
    d = os.path.join(work, f"overlap_{overlap}")
    r = run_case(binary, d, pair_scene(2e-4, 2e-5, 0.2), {"grains.csv": state})
    return {"overlap_over_d": overlap, "run": r}


def settling_speed():
    """Stokes settling speed of the grain in water: (rho_p - rho_f) g d^2 / (18 rho_f nu)."""
    return (RHO - 1000) * 9.81 * (2 * RADIUS) ** 2 / (18 * 1000 * 1e-6)


def settled_bed(binary, work):
    """400 grains settled on the floor of a 2 x 2 mm walled box (periodic in z)."""
    d = os.path.join(work, "bed")
    scene = f"""[run]
end_time = 0.1
dt = 1e-4
[domain]
lx = 2e-3
ly = 3e-3
lz = 2e-3
[grains]
{MATERIAL}settled_speed = 2e-3
settled_window = 0.005
seed = 7
[[insert]]
count = 400
hi_x = 2e-3
hi_y = 2.5e-3
hi_z = 2e-3
velocity_y = -0.1
"""
    r = run_case(binary, d, scene)
    if r.get("exit_code") != 0:
        raise SystemExit(f"stability: the bed did not settle: {r}")
    with open(os.path.join(d, "out", "grains_final.csv")) as f:
        return f.read()


def fired(binary, work, bed, multiple):
    """A grain fired straight down at `multiple` times the settling speed from 1 d above the bed."""
    rows = list(csv.DictReader(bed.splitlines()))
    top = max(float(r["y"]) + float(r["radius"]) for r in rows)
    speed = multiple * settling_speed()
    start = top + 3 * RADIUS
    state = bed + grain_row(len(rows) + 10, 1e-3, start, 1e-3, vy=-speed)
    end = 2 * RADIUS / speed + 5e-4
    d = os.path.join(work, f"fired_{multiple}")
    scene = pair_scene(end, end / 40, 0.2, gravity=9.81, height=3e-3, top_wall=False)
    r = run_case(binary, d, scene, {"grains.csv": state})
    delta = hertz(speed)[0]  # as against an equal grain at rest in the bed
    return {"times_settling_speed": multiple, "speed_m_s": speed,
            "hertz_peak_overlap_over_d": delta / (2 * RADIUS), "run": r}


# --- coupling: the lagged explicit drag exchange in a fixed bed --------------------------------

BED_CELLS = 8  # cells per side of the cubic box; one lattice constant per cell


def bed_lattice(kind, spacing):
    """Fixed grains of d = 0.2 mm on a simple cubic ("cubic") or body-centred cubic ("bcc")
    lattice of constant `spacing`, filling a box of BED_CELLS lattice constants, periodic in x
    and z (the bcc corner grains on the walls y = 0 and L are left out)."""
    offsets = [(0.5, 0.5, 0.5)] if kind == "cubic" else [(0.5, 0.75, 0.5), (0.0, 0.25, 0.0)]
    rows, i = [STATE_HEADER], 0
    for a in range(BED_CELLS):
        for b in range(BED_CELLS):
            for c in range(BED_CELLS):
                for o in offsets:
                    x, y, z = ((a + o[0]) * spacing, (b + o[1]) * spacing, (c + o[2]) * spacing)
                    rows.append(f"{i},0,{x!r},{y!r},{z!r},0,0,0,0,0,0,{RADIUS!r},1\n")
                    i += 1
    return "".join(rows)


def uniform_field(length, u):
    """A stored fluid field of BED_CELLS^3 uniform cells, the velocity u along x everywhere."""
    n = BED_CELLS
    data = b"BARCHAN-FLUID-1\n" + struct.pack("<3q", n, n, n) + \
        struct.pack("<4d", length, length, length, 0)
    data += struct.pack(f"<{n + 1}d", *[j * length / n for j in range(n + 1)])
    data += struct.pack(f"<{n ** 3}d", *[u] * n ** 3)
    data += struct.pack(f"<{n * (n + 1) * n}d", *[0.0] * (n * (n + 1) * n))
    data += struct.pack(f"<{n ** 3}d", *[0.0] * n ** 3)
    return data


def bed_scene(length, formulation, number, steps, dem_fraction):
    """Water (nu = 1e-6) between free-slip walls, unforced, through the fixed bed: every force on,
    explicit drag, the fluid step capped by coupling.drag_number alone (the DEM step a small
    fraction of it, so that rounding the fluid step to whole DEM steps hardly moves it)."""
    return f"""[run]
end_time = 100.0
dt = 0.05
max_steps = {steps}
[domain]
lx = {length!r}
ly = {length!r}
lz = {length!r}
[fluid]
nx = {BED_CELLS}
ny = {BED_CELLS}
nz = {BED_CELLS}
stretching = 0.0
bottom = "free_slip"
top = "free_slip"
subgrid_model = "none"
forcing = "none"
viscosity = 1e-6
initial_field = "u.field"
[grains]
{GRAIN_MATERIAL}boundary_x = "periodic"
boundary_y = "periodic"  # the fixed grains straddle the fluid's walls, as the lattice goes on
boundary_z = "periodic"
diameter_min = {2 * RADIUS}
diameter_mean = {2 * RADIUS}
gravity = 0.0
dt_fraction = {dem_fraction!r}
allow_large_dt = {"true" if dem_fraction > 0.3 else "false"}  # the grains never move
initial_state = "grains.csv"
[coupling]
formulation = "{formulation}"
drag_number = {number!r}
allow_large_drag_number = {"true" if number > 0.5 else "false"}
[output]
timeseries_every = 1
checkpoint_every_steps = 2
"""


def centre_velocity(path):
    """u of the centre cell of a BED_CELLS^3 fluid_final.field (docs/outputs.md layout)."""
    with open(path, "rb") as f:
        data = f.read()
    n = BED_CELLS
    at = 16 + 24 + 32 + 8 * (n + 1)
    return struct.unpack_from("<d", data, at + 8 * ((n // 2 * n + n // 2) * n + n // 2))[0]


def exchange_growth(a, c):
    """The growth per step of a uniform flow through a bed that holds its grains: the fluid gets
    -a u^n from the drag (a = dt x its drag rate) and -c (u^n - u^{n-1}) from the virtual mass
    (c = C_vm phi, over eps volume-averaged), so z^2 + (a + c - 1) z - c = 0; the root of larger
    modulus (docs/numerics.md, "Stability and the implicit drag")."""
    b = a + c - 1
    root = math.sqrt(b * b + 4 * c)
    return max(((-b + root) / 2, (-b - root) / 2), key=abs)


WINDOW = 7  # steps between the two runs of a bed case: odd, so the ratio keeps the growth's sign


def bed_case(binary, work, bed, number, u0=1e-12, tag=""):
    """The fixed bed at a drag number, run for steps - WINDOW and for steps: the growth per step
    of u in the centre cell between the two (away from the walls, where a bcc bed thins), and the
    theory at the measured dt x rate and c."""
    name, kind, spacing, formulation, dem_fraction, steps = bed
    length = BED_CELLS * spacing
    files = {"grains.csv": bed_lattice(kind, spacing), "u.field": uniform_field(length, u0)}
    runs = []
    for n in (steps - WINDOW, steps):
        d = os.path.join(work, f"bed_{name}_{number}{tag}_{n}")
        runs.append((d, run_case(binary, d, bed_scene(length, formulation, number, n,
                                                      dem_fraction), files)))
    d, r = runs[-1]
    row = {"drag_number": number, "runs": [r for _, r in runs]}
    if any(r.get("exit_code") != 0 for _, r in runs):
        return row
    with open(os.path.join(d, "out", "timeseries.csv")) as f:
        last = list(csv.DictReader(f))[-1]
    with open(os.path.join(d, "out", "summary.json")) as f:
        coupling = json.load(f)["results"]["coupling"]
    a = float(last["dt"]) * coupling["fluid_drag_rate_per_s"]
    c = coupling["added_mass_ratio"]
    before, after = (centre_velocity(os.path.join(x, "out", "fluid_final.field")) for x, _ in runs)
    ratio = after / before
    row.update({"dt_times_rate": a, "added_mass_ratio": c,
                "smallest_voidage": coupling["smallest_voidage"],
                "growth_per_step": math.copysign(abs(ratio) ** (1 / WINDOW), ratio),
                "theory": exchange_growth(a, c),
                "final_bulk_velocity": float(last["bulk_velocity"])})
    return row


# name, lattice, lattice constant, formulation, DEM step / t_R, steps: a loose bed in both
# formulations (c = 0.13, 0.18) and a dense one volume-averaged (c = 0.82: there 0.5 / rate, the
# cap without the virtual mass's share, would be past the limit). The dense bed's two roots are
# close in modulus (their product is -c), so it runs longer for the larger to dominate.
BEDS = [("cubic_paper", "cubic", 2.5e-4, "paper", 1.0, 20),
        ("cubic_averaged", "cubic", 2.5e-4, "volume_averaged", 1.0, 20),
        ("bcc_averaged", "bcc", 2.38e-4, "volume_averaged", 0.05, 100)]


def drag_map(binary, work, beds, numbers, long_steps):
    maps = []
    for bed in beds:
        rows = [bed_case(binary, work, bed, n) for n in numbers]
        limit = None
        for a, b in zip(rows, rows[1:]):
            ga, gb = a.get("growth_per_step"), b.get("growth_per_step")
            if ga is not None and gb is not None and abs(ga) <= 1 < abs(gb):
                limit = a["drag_number"] + (1 - abs(ga)) / (abs(gb) - abs(ga)) * \
                    (b["drag_number"] - a["drag_number"])
        maps.append({"bed": bed[0], "formulation": bed[3], "rows": rows,
                     "measured_limit": limit, "theory_limit": 2.0})
    # Runs that must stop as they start: touching bcc grains volume-averaged (c = 1.06: no explicit
    # step is stable), and the dense bed with a DEM step longer than the exchange's cap.
    refused = {"too_dense": ("bcc_touching", "bcc", 2.3095e-4, "volume_averaged", 0.05, 20),
               "dem_step_too_long": BEDS[2][:4] + (1.0, 20)}
    result = {"beds": maps}
    for key, bed in refused.items():
        result[key] = bed_case(binary, work, bed, 0.5)
        for r in result[key]["runs"]:
            if r.get("exit_code") != 1:
                r["problems"].append("ran, where it should stop with an error")
                r["clean"] = False
    if long_steps:
        # Past the limit for long, from a flow the bed should stop: the amplitude grows until the
        # CFL step takes over, then it is held.
        long = bed_case(binary, work, BEDS[0][:5] + (long_steps,), 3.0, 1e-5, "_long")
        long["silent"] = all(r.get("exit_code") == 0 for r in long["runs"]) and \
            abs(long.get("final_bulk_velocity", 0)) > 1e-5
        result["past_the_limit"] = long
    return result


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--build", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--quick", action="store_true", help="the subset scripts/test runs")
    args = parser.parse_args()
    binary = os.path.abspath(os.path.join(args.build, "bin", "barchan"))
    work = os.path.join(args.out, "runs")
    os.makedirs(work, exist_ok=True)

    if args.quick:
        cfls, long_steps = [1.6, 1.9], 200
        impacts = [(1.0, 0.5), (3.0, 0.2)]
        multiples = [100]
        beds, numbers, bed_long_steps = BEDS[:1], [1.9, 2.1], 0
    else:
        cfls = [round(1.0 + 0.1 * k, 1) for k in range(16)]
        long_steps = 400
        impacts = [(v, f) for v in (0.1, 1.0, 3.0) for f in (0.2, 0.3, 0.5, 0.7, 1.0)]
        multiples = [10, 30, 100]
        beds, numbers, bed_long_steps = BEDS, [0.5, 1.0, 1.5, 1.8, 1.9, 2.0, 2.1, 2.2, 2.5], 400
    result = {"bench": "stability", "form": "quick" if args.quick else "full"}
    result["fluid"] = fluid_map(binary, work, cfls, 2.5, long_steps)
    result["dem_step"] = {"rayleigh_time_s": rayleigh_time(),
                          "rows": [impact(binary, work, v, f) for v, f in impacts]}
    result["overlap"] = [overlapping(binary, work, o) for o in (0.03, 0.2)]
    result["drag_exchange"] = drag_map(binary, work, beds, numbers, bed_long_steps)
    bed = settled_bed(binary, work)
    result["fired"] = {"settling_speed_m_s": settling_speed(),
                       "rows": [fired(binary, work, bed, m) for m in multiples]}

    runs = []
    for key in ("fluid", "dem_step", "fired"):
        for row in result[key]["rows"]:
            runs.append(row["run"])
    runs += [row["run"] for row in result["overlap"]] + [result["fluid"]["past_the_limit"]["run"]]
    drag = result["drag_exchange"]
    runs += [r for m in drag["beds"] for row in m["rows"] for r in row["runs"]]
    runs += drag["too_dense"]["runs"] + drag["dem_step_too_long"]["runs"]
    runs += drag.get("past_the_limit", {}).get("runs", [])
    for r in runs:
        if r.get("exit_code") == 0:
            r.pop("stderr", None)  # a passing run's is empty
    unclean = [r for r in runs if not r["clean"]]
    result["clean_failures"] = {"runs": len(runs),
                                "failed": sum(r.get("exit_code") == 1 for r in runs),
                                "hung": sum(r["hung"] for r in runs),
                                "unclean": len(unclean),
                                "problems": [p for r in unclean for p in r["problems"]]}
    with open(os.path.join(args.out, "stability.json"), "w") as f:
        json.dump(result, f, indent=1)
    print(json.dumps(result))
    return 1 if unclean else 0


if __name__ == "__main__":
    sys.exit(main())
