#!/usr/bin/env bash
# perf/device_check.sh BUILD_DIR [OUT_DIR]: the GPU check of the DEM device step (docs/benchmarks.md,
# "On a GPU"). BUILD_DIR is a CUDA build of barchan (cmake --preset cuda against a Kokkos 4.x with
# CUDA that Kokkos_ROOT names). Runs, one after the other:
#   1. bench dem at 2e5 grains with the half and with the full Verlet list, and with the full list
#      and the contact springs in float (no peer);
#   2. 3 fluid steps of cases/barchans_aligned.toml from the stand-ins docs/running.md describes:
#      the piles of cases/piles_aligned.toml 0.019 s into their fall, and the laminar start in
#      place of the precursor's field; once as a user runs it (particle-steps/s) and once with
#      run.profile = true (the phase split, every phase fenced);
#   3. where mpiexec and the build's unit tests are there, the decomposition tests on 2 ranks
#      sharing the GPU: the DEM decomposed, the fluid in slabs and pencils through the cuFFT
#      decomposed Poisson solve, the coupling between them (pass or fail, and the tail of the log);
# and prints one JSON line: particle-steps/s, the counts per substep and the phase splits, against
# the goal of 1.2e9 particle-steps/s at 2e5 grains (240 s of barchans_aligned in 6 h).
# BARCHAN_DEVICE_CHECK_SMALL=1 runs the same steps at a size a CPU finishes in minutes (2000
# grains in the bench, the small piles), to check the script itself.
set -euo pipefail
build=${1:?usage: perf/device_check.sh BUILD_DIR [OUT_DIR]}
root=$(cd "$(dirname "$0")/.." && pwd)
out=${2:-$root/out/device_check}
bin=$(cd "$build" && pwd)/bin
for exe in barchan bench_dem; do
  [[ -x $bin/$exe ]] || { echo "perf/device_check.sh: $bin/$exe is missing (build $build first)" >&2; exit 2; }
done
if [[ -e $out ]]; then
  echo "perf/device_check.sh: $out exists; give another OUT_DIR or remove it" >&2
  exit 2
fi
mkdir -p "$out"
particles=200000 steps=2000 piles=piles_aligned
if [[ ${BARCHAN_DEVICE_CHECK_SMALL:-0} == 1 ]]; then particles=2000 steps=100 piles=piles_aligned_small; fi

for variant in half full full_float; do
  list=${variant%_float} history=double
  [[ $variant == *_float ]] && history=float
  echo "device_check: bench dem, $particles grains, $list list, $history springs" >&2
  "$bin/bench_dem" --particles "$particles" --steps "$steps" --repeats 3 --list "$list" --batch 50 \
    --history "$history" 2> "$out/bench_dem_$variant.log" | tail -n 1 > "$out/bench_dem_$variant.json"
done

echo "device_check: $piles, the first 0.019 s of the fall" >&2
"$bin/barchan" run "$root/cases/$piles.toml" --out "$out/piles" \
  --set run.end_time=0.019 > "$out/piles.log" 2>&1
# barchans_aligned with the stand-ins: its own file, the pile's grains, no stored field.
sed -e "s|^initial_state = .*|initial_state = \"$out/piles/grains_final.csv\"|" \
    -e '/^initial_field = /d' "$root/cases/barchans_aligned.toml" > "$out/barchans_standin.toml"
for profile in false true; do
  echo "device_check: barchans_aligned, 3 fluid steps, run.profile = $profile" >&2
  "$bin/barchan" run "$out/barchans_standin.toml" --out "$out/barchans_profile_$profile" \
    --set run.max_steps=3 --set run.profile=$profile > "$out/barchans_profile_$profile.log" 2>&1
done

mpi_tests=skipped
if command -v mpiexec > /dev/null && [[ -x $bin/barchan_unit_tests ]]; then
  echo "device_check: the decomposition tests on 2 ranks" >&2
  if ${BARCHAN_MPIEXEC:-mpiexec --oversubscribe --allow-run-as-root} -n 2 \
      "$bin/barchan_unit_tests" "[decomposition]" > "$out/decomposition_tests.log" 2>&1; then
    mpi_tests=passed
  else
    mpi_tests=failed
  fi
fi

python3 - "$out" "$mpi_tests" <<'PY'
import json, os, sys
out = sys.argv[1]
def load(name):  # a JSON file, or the last line of a log
    with open(os.path.join(out, name)) as f:
        text = f.read().strip()
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return json.loads(text.splitlines()[-1])
keys = ["particle_steps_per_s", "launches_per_substep", "fences_per_substep",
        "deep_copies_per_substep", "allocations_per_substep", "rebuilds_per_1000_steps",
        "neighbors_per_particle", "history_precision", "bytes_per_grain_step_modelled", "phases",
        "execution_space"]
result = {"check": "device", "goal_particle_steps_per_s": 1.2e9}
for variant in ("half", "full", "full_float"):
    bench = load(f"bench_dem_{variant}.json")
    result[f"bench_dem_{variant}"] = {k: bench.get(k) for k in keys}
for profile in ("false", "true"):
    summary = load(f"barchans_profile_{profile}/summary.json")
    result[f"barchans_aligned_profile_{profile}"] = {
        k: summary.get(k) for k in ("steps", "wall_s", "particle_steps_per_s", "phases_fenced",
                                    "phases")}
result["decomposition_tests_2_ranks"] = sys.argv[2]
if sys.argv[2] != "skipped":
    with open(os.path.join(out, "decomposition_tests.log")) as f:
        result["decomposition_tests_tail"] = f.read()[-600:]
result["build"] = load("bench_dem_full.json").get("build")
print(json.dumps(result))
PY
