#!/usr/bin/env bash
# driver for the 2026-12-25 (twelfth session) GPU batch (issue 21, second target): the legged policies on two goals
# under perception with 3 x 100 trials per cell (the CPU's 6 x 20 left CoLF 0.26 and MAPPO (AAC) 0.23, a 95 % interval
# of +-0.11 on their difference). Evaluation only, no training. Cells, in order of priority (the pool runs them in this
# order, WORKERS at a time):
#   1. two goals, both robots perceiving: colf_legged, mappo_aac_legged, colf_no_ce_legged and the three CoLF clip picks
#      of ../legged_train_gpu_2026-12-25c_clip/picked (trial seeds 0-2);
#   2. two goals, the leader given the true object and goal (--leader-perception oracle): colf_legged, mappo_aac_legged;
#   3. one goal, both perceiving: colf_legged, mappo_aac_legged.
# A 4-trial, 1 s smoke run on cuda:0 first compiles the kernels; if it fails the pool runs on the host's CPU cores
# with 40 trials per cell instead (DEVICE=cpu, written in log.txt). Run from /tmp/repo.
set -uo pipefail
R=/tmp/colf-gpu/r; mkdir -p $R/evals /tmp/colf-gpu/pack
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
t0=$(date +%s)
stamp() { echo "$1 at $(( $(date +%s) - t0 )) s ($(date -u +%H:%M:%S) UTC)" | tee -a $R/log.txt; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader > $R/gpu.txt
lscpu | grep -E "Model name|^CPU\(s\)" >> $R/gpu.txt
python3 -c "import mujoco, mujoco_warp, newton, warp, torch; print('mujoco', mujoco.__version__, 'newton', newton.__version__, 'warp', warp.__version__, 'torch', torch.__version__)" >> $R/gpu.txt 2>&1
(nvidia-smi --query-gpu=timestamp,utilization.gpu,memory.used --format=csv -l 30 > $R/smi.csv 2>&1 &)
stamp start
DEVICE=cuda:0; TRIALS=${TRIALS:-100}; WORKERS=${WORKERS:-4}
E="--robot legged --contact free --perception builtin --json"
if python3 -m colf_mb eval --checkpoint colf_legged $E --scenario two_goal --trials 4 --seed 0 --episode-length-s 1 --device cuda:0 > $R/smoke.json 2> $R/smoke.err; then
  stamp "smoke on cuda:0 passed"
else
  DEVICE=cpu; TRIALS=40; WORKERS=15; stamp "smoke on cuda:0 failed (smoke.err); the pool runs on the CPU, 40 trials a cell"
fi
P=docs/results/legged_train_gpu_2026-12-25c_clip/picked
jobs=()
for s in 0 1 2; do
  for c in colf_legged mappo_aac_legged colf_no_ce_legged $P/colf_clip_seed0_model_000300.pt $P/colf_clip_seed1_model_000150.pt $P/colf_clip_seed2_model_000100.pt; do
    jobs+=("$c two_goal perceive $s"); done; done
for s in 0 1 2; do for c in colf_legged mappo_aac_legged; do jobs+=("$c two_goal oracle $s"); done; done
for s in 0 1 2; do for c in colf_legged mappo_aac_legged; do jobs+=("$c one_goal perceive $s"); done; done
run_one() {
  set -- $1; c=$1; scen=$2; leader=$3; s=$4; name=$(basename $c .pt)
  out=$R/evals/${name}_${scen}_leader-${leader}_seed${s}_${TRIALS}.json
  a=$(date +%s)
  python3 -m colf_mb eval --checkpoint $c $E --scenario $scen --leader-perception $leader --trials $TRIALS --seed $s --device $DEVICE > $out 2> $out.err
  echo "$name $scen $leader seed $s rc=$? $(( $(date +%s) - a )) s" >> $R/log.txt
}
export -f run_one; export R E TRIALS DEVICE
printf '%s\n' "${jobs[@]}" | xargs -P $WORKERS -I{} bash -c 'run_one "{}"'
stamp "evaluated"
cd /tmp/colf-gpu && tar -czf pack/evals.tgz r
stamp packed
