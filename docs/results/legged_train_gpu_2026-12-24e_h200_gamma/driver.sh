#!/usr/bin/env bash
# driver for the 2026-12-24 (fifth session) GPU batch (issue 21): the recipe of the 2026-12-24 00:34 H200 batch
# (fine-tuned from the shipped base colf, observation statistics refit (auto), 256 envs x 24 steps, fixed lr 1e-4)
# with one change: the discount, --gamma 0.995 (horizon 1/(1-gamma) = 200 control steps, 4 s at 50 Hz) or 0.998
# (500 steps, 10 s), against 0.99 (2 s). CoLF, seeds 0-2 each; every 100th checkpoint on the host's CPU on the
# selection set (seed 200, 50 trials) while they train, each run's top 2 then on the report sets (seeds 100-102,
# 100 trials). Run from /tmp/repo.
set -uo pipefail
R=/tmp/colf-gpu/r; mkdir -p $R /tmp/colf-gpu/runs
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
t0=$(date +%s)
stamp() { echo "$1 at $(( $(date +%s) - t0 )) s ($(date -u +%H:%M:%S) UTC)" | tee -a $R/log.txt; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader > $R/gpu.txt
lscpu | grep -E "Model name|^CPU\(s\)" >> $R/gpu.txt
python3 -c "import mujoco, mujoco_warp, newton, warp, torch; print('mujoco', mujoco.__version__, 'newton', newton.__version__, 'warp', warp.__version__, 'torch', torch.__version__)" >> $R/gpu.txt 2>&1
stamp start
WALL=${WALL:-840}
F="--robot legged --scenario train --contact free --num-envs 256 --num-steps-per-env 24 --schedule fixed --learning-rate 1e-4 --save-interval 50 --log-interval 10 --torch-threads 1 --total-steps 400000000 --no-progress --device cuda:0"
for g in 995 998; do for s in 0 1 2; do
  ( timeout $((WALL + 480)) python3 -m colf_mb train --method colf --seed $s --init-from colf --gamma 0.$g $F --max-wall-s $WALL --out /tmp/colf-gpu/runs --run-name colf_g${g}_seed$s > $R/train_colf_g${g}_seed$s.log 2>&1; echo "train g$g $s rc=$?" >> $R/log.txt; stamp "train g$g $s" ) &
done; done
sleep 60
OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 python3 -m studies.select_checkpoints /tmp/colf-gpu/runs --every 100 --trials 50 --seed 200 --workers ${WORKERS:-9} --watch --idle-s 900 --top 2 --pack --report-seeds 100,101,102 --report-trials 100 --out $R/selection > $R/selection.txt 2>&1 &
wait
stamp "all done"
