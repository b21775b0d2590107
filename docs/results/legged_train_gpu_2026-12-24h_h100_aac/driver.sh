#!/usr/bin/env bash
# driver for the 2026-12-24/25 (eighth session) GPU batch (issue 21): CoLF and MAPPO (AAC) on legs at one budget.
# The recipe of the 2026-12-24 20:39 H200 batch (fine-tuned from the shipped base checkpoint of the same method,
# observation statistics refit (auto), fixed lr 1e-4, 24 steps an iteration, 4 minibatches) with 4,096 environments
# a run (98,304 samples an iteration, twice that batch's 2,048), CoLF seeds 0-2 and MAPPO (AAC) seeds 0-2 side by side,
# each for the same wall clock. Every 50th checkpoint on the host's CPU on the selection set (seed 200, 50 trials)
# while they train, each run's pick then on the report sets (seeds 100-102, 100 trials). Run from /tmp/repo.
set -uo pipefail
R=/tmp/colf-gpu/r; mkdir -p $R /tmp/colf-gpu/runs
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
t0=$(date +%s)
stamp() { echo "$1 at $(( $(date +%s) - t0 )) s ($(date -u +%H:%M:%S) UTC)" | tee -a $R/log.txt; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader > $R/gpu.txt
lscpu | grep -E "Model name|^CPU\(s\)" >> $R/gpu.txt
python3 -c "import mujoco, mujoco_warp, newton, warp, torch; print('mujoco', mujoco.__version__, 'newton', newton.__version__, 'warp', warp.__version__, 'torch', torch.__version__)" >> $R/gpu.txt 2>&1
(nvidia-smi --query-gpu=timestamp,utilization.gpu,memory.used --format=csv -l 30 > $R/smi.csv 2>&1 &)
stamp start
WALL=${WALL:-1150}; N=${N:-4096}
F="--robot legged --scenario train --contact free --num-envs $N --num-steps-per-env 24 --schedule fixed --learning-rate 1e-4 --save-interval 50 --log-interval 10 --torch-threads 1 --total-steps 400000000 --no-progress --device cuda:0"
for job in "colf 0" "colf 1" "colf 2" "mappo_aac 0" "mappo_aac 1" "mappo_aac 2"; do set -- $job; m=$1; s=$2; name=${m}_n${N}_seed$s
  ( timeout $((WALL + 480)) python3 -m colf_mb train --method $m --seed $s --init-from $m $F --max-wall-s $WALL --out /tmp/colf-gpu/runs --run-name $name > $R/train_$name.log 2>&1; echo "train $name rc=$?" >> $R/log.txt; stamp "train $name" ) &
done
sleep 60
OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 python3 -m studies.select_checkpoints /tmp/colf-gpu/runs --every 50 --trials 50 --seed 200 --workers ${WORKERS:-9} --watch --idle-s 900 --top 2 --pack --report-seeds 100,101,102 --report-trials 100 --out $R/selection > $R/selection.txt 2>&1 &
wait
stamp "all done"
