#!/usr/bin/env bash
# A pool of `colf-mb eval` runs on one GPU: the shared part of a results folder's GPU driver (the environment record, the
# kernel-compiling smoke run, the pool, the log), so that a batch's driver.sh only lists its cells. Run from the
# repository root on the device after the wheels are installed into /tmp/site (../shared/gpu/README.md):
#   bash studies/gpu_eval_pool.sh JOBS
# JOBS: a file of cells, one per line, "CHECKPOINT SCENARIO LEADER SEED [TAG [FLAG ...]]" (LEADER: perceive or oracle, the
# --leader-perception; TAG names the cell's extra flags in the file name, "-" for none; lines starting with # are skipped).
# Environment: R (output folder, default /tmp/colf-gpu/r), FLAGS (flags of every cell, default the legged robots in free
# contact under the built-in grounder), TRIALS (100), WORKERS (evaluations at a time, 6), DEVICE (cuda:0).
# Writes R/gpu.txt (card, host CPU, versions), R/smi.csv (utilisation every 30 s), R/log.txt (times, each cell's exit
# status), R/evals/NAME_SCENARIO_leader-LEADER_seedSEED_TRIALS[_TAG].json (+ .err), and R/../pack/evals.tgz of R.
# A failed smoke run (4 trials, 1 s, on DEVICE) stops the pool: its error is in R/smoke.err.
set -uo pipefail
jobs_file=${1:?usage: bash studies/gpu_eval_pool.sh JOBS}
R=${R:-/tmp/colf-gpu/r}; mkdir -p "$R/evals" "$R/../pack"
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
export R TRIALS=${TRIALS:-100} DEVICE=${DEVICE:-cuda:0}
export FLAGS=${FLAGS:-"--robot legged --contact free --perception builtin --json"}
WORKERS=${WORKERS:-6}
t0=$(date +%s)
stamp() { echo "$1 at $(( $(date +%s) - t0 )) s ($(date -u +%H:%M:%S) UTC)" | tee -a "$R/log.txt"; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader > "$R/gpu.txt"
lscpu | grep -E "Model name|^CPU\(s\)" >> "$R/gpu.txt"
python3 -c "import mujoco, mujoco_warp, newton, warp, torch; print('mujoco', mujoco.__version__, 'newton', newton.__version__, 'warp', warp.__version__, 'torch', torch.__version__)" >> "$R/gpu.txt" 2>&1
(nvidia-smi --query-gpu=timestamp,utilization.gpu,memory.used --format=csv -l 30 > "$R/smi.csv" 2>&1 &)
stamp "start, $WORKERS at a time, $TRIALS trials a cell, flags: $FLAGS"
first=$(grep -v '^#' "$jobs_file" | grep -v '^[[:space:]]*$' | head -1)
set -- $first
tag_flags=""; [ $# -gt 5 ] && tag_flags="${*:6}"
if ! python3 -m colf_mb eval --checkpoint "$1" $FLAGS $tag_flags --scenario "$2" --trials 4 --seed 0 --episode-length-s 1 \
    --device "$DEVICE" > "$R/smoke.json" 2> "$R/smoke.err"; then
  stamp "smoke on $DEVICE failed (smoke.err): the pool does not run"; tail -5 "$R/smoke.err"; exit 1
fi
stamp "smoke on $DEVICE passed (the kernels are compiled)"
run_one() {
  set -- $1; c=$1; scen=$2; leader=$3; s=$4; tag=${5:--}; name=$(basename "$c" .pt)
  suffix=""; [ "$tag" != "-" ] && suffix="_$tag"
  out=$R/evals/${name}_${scen}_leader-${leader}_seed${s}_${TRIALS}${suffix}.json
  a=$(date +%s)
  python3 -m colf_mb eval --checkpoint "$c" $FLAGS "${@:6}" --scenario "$scen" --leader-perception "$leader" --trials "$TRIALS" \
    --seed "$s" --device "$DEVICE" > "$out" 2> "$out.err"
  echo "$name $scen $leader seed $s $tag rc=$? $(( $(date +%s) - a )) s ($(date -u +%H:%M:%S) UTC)" >> "$R/log.txt"
}
export -f run_one
grep -v '^#' "$jobs_file" | grep -v '^[[:space:]]*$' | xargs -P "$WORKERS" -I{} bash -c 'run_one "{}"'
stamp "evaluated"
(cd "$R/.." && tar -czf pack/evals.tgz "$(basename "$R")")
stamp packed
