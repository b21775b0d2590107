#!/usr/bin/env bash
# driver for the 2026-12-24 (seventh session) GPU batch (issue 21): longer budgets per seed for CoLF on legs.
# The recipe of the 2026-12-24 00:34 H200 refit batch (fine-tuned from the shipped base colf, observation
# statistics refit (auto), fixed lr 1e-4, 24 steps an iteration, 4 minibatches), seeds 0-2, with more environments per
# run, so more env-steps in the same wall clock (the refit batch's 256 environments ran about 5,700 env-steps/s a run):
#   a) 1,024 envs x 24 steps (24,576 samples an iteration, four times the refit batch's);
#   b) 2,048 envs x 24 steps (49,152 samples an iteration).
# First, the env step's own rate at 16,384 legged environments (the follower_motion writes since stop 46).
# Every 50th checkpoint on the host's CPU on the selection set (seed 200, 50 trials) while they train, each run's
# top 2 then on the report sets (seeds 100-102, 100 trials). Run from /tmp/repo.
set -uo pipefail
R=/tmp/colf-gpu/r; mkdir -p $R /tmp/colf-gpu/runs
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
t0=$(date +%s)
stamp() { echo "$1 at $(( $(date +%s) - t0 )) s ($(date -u +%H:%M:%S) UTC)" | tee -a $R/log.txt; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader > $R/gpu.txt
lscpu | grep -E "Model name|^CPU\(s\)" >> $R/gpu.txt
python3 -c "import mujoco, mujoco_warp, newton, warp, torch; print('mujoco', mujoco.__version__, 'newton', newton.__version__, 'warp', warp.__version__, 'torch', torch.__version__)" >> $R/gpu.txt 2>&1
stamp start
timeout 150 python3 -m colf_mb bench env --device cuda:0 --robot legged --num-envs 16384 --steps 200 --json > $R/bench_legged_16384.json 2> $R/bench.log
echo "bench rc=$?" >> $R/log.txt; stamp bench
WALL=${WALL:-800}
F="--robot legged --scenario train --contact free --num-steps-per-env 24 --schedule fixed --learning-rate 1e-4 --save-interval 50 --log-interval 10 --torch-threads 1 --total-steps 400000000 --no-progress --device cuda:0"
for job in "1024 0" "1024 1" "1024 2" "2048 0" "2048 1" "2048 2"; do set -- $job; n=$1; s=$2; name=colf_n${n}_seed$s
  ( timeout $((WALL + 480)) python3 -m colf_mb train --method colf --seed $s --init-from colf --num-envs $n $F --max-wall-s $WALL --out /tmp/colf-gpu/runs --run-name $name > $R/train_$name.log 2>&1; echo "train $name rc=$?" >> $R/log.txt; stamp "train $name" ) &
done
sleep 60
OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 python3 -m studies.select_checkpoints /tmp/colf-gpu/runs --every 50 --trials 50 --seed 200 --workers ${WORKERS:-9} --watch --idle-s 900 --top 2 --pack --report-seeds 100,101,102 --report-trials 100 --out $R/selection > $R/selection.txt 2>&1 &
wait
stamp "all done"
