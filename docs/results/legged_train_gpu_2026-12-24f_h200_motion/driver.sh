#!/usr/bin/env bash
# driver for the 2026-12-24 (sixth session) GPU batch (issue 21): the recipe of the 2026-12-24 00:34 H200 batch
# (fine-tuned from the shipped base colf, observation statistics refit (auto), 256 envs x 24 steps, fixed lr 1e-4)
# for the method colf_motion (CoLF whose follower also sees the box's planar velocity in its frame), seeds 0-2,
# beside plain colf seeds 3-5 (three more seeds of the baseline, on the same card in the same batch). Every 100th
# checkpoint on the host's CPU on the selection set (seed 200, 50 trials) while they train, each run's top 2 then
# on the report sets (seeds 100-102, 100 trials). Run from /tmp/repo.
set -uo pipefail
R=/tmp/colf-gpu/r; mkdir -p $R /tmp/colf-gpu/runs
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
t0=$(date +%s)
stamp() { echo "$1 at $(( $(date +%s) - t0 )) s ($(date -u +%H:%M:%S) UTC)" | tee -a $R/log.txt; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader > $R/gpu.txt
lscpu | grep -E "Model name|^CPU\(s\)" >> $R/gpu.txt
python3 -c "import mujoco, mujoco_warp, newton, warp, torch; print('mujoco', mujoco.__version__, 'newton', newton.__version__, 'warp', warp.__version__, 'torch', torch.__version__)" >> $R/gpu.txt 2>&1
git log -1 --format=%H >> $R/gpu.txt 2>/dev/null || true
stamp start
WALL=${WALL:-840}
F="--robot legged --scenario train --contact free --num-envs 256 --num-steps-per-env 24 --schedule fixed --learning-rate 1e-4 --save-interval 50 --log-interval 10 --torch-threads 1 --total-steps 400000000 --no-progress --device cuda:0"
for job in "colf_motion 0" "colf_motion 1" "colf_motion 2" "colf 3" "colf 4" "colf 5"; do set -- $job; m=$1; s=$2
  ( timeout $((WALL + 480)) python3 -m colf_mb train --method $m --seed $s --init-from colf $F --max-wall-s $WALL --out /tmp/colf-gpu/runs --run-name ${m}_seed$s > $R/train_${m}_seed$s.log 2>&1; echo "train $m $s rc=$?" >> $R/log.txt; stamp "train $m $s" ) &
done
sleep 60
OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 python3 -m studies.select_checkpoints /tmp/colf-gpu/runs --every 100 --trials 50 --seed 200 --workers ${WORKERS:-9} --watch --idle-s 900 --top 2 --pack --report-seeds 100,101,102 --report-trials 100 --out $R/selection > $R/selection.txt 2>&1 &
wait
stamp "all done"
