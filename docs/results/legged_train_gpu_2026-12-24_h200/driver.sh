#!/usr/bin/env bash
# driver for the 2026-12-23 night GPU batch (issue 21): CoLF and MAPPO (AAC), seeds 0-2, fine-tuned on legs
# from the shipped base checkpoints with the observation statistics refit (init_from_obs_stats auto -> refit), the
# 2026-12-23 evening recipe otherwise (256 envs x 24 steps, fixed lr 1e-4); every 100th checkpoint evaluated on the
# host's CPU on the selection set (seed 200, 50 trials) while they train. Run from /tmp/repo.
set -uo pipefail
R=/tmp/colf-gpu/r; mkdir -p $R
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
t0=$(date +%s)
stamp() { echo "$1 at $(( $(date +%s) - t0 )) s ($(date -u +%H:%M:%S) UTC)" | tee -a $R/log.txt; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader > $R/gpu.txt
lscpu | grep -E "Model name|^CPU\(s\)" >> $R/gpu.txt
python3 -c "import mujoco, mujoco_warp, newton, warp, torch; print('mujoco', mujoco.__version__, 'newton', newton.__version__, 'warp', warp.__version__, 'torch', torch.__version__)" >> $R/gpu.txt 2>&1
stamp start
WALL=${WALL:-720}
F="--robot legged --scenario train --contact free --num-envs 256 --num-steps-per-env 24 --schedule fixed --learning-rate 1e-4 --save-interval 50 --log-interval 10 --torch-threads 1 --total-steps 400000000 --no-progress --device cuda:0"
for m in ${METHODS:-colf mappo_aac}; do for s in 0 1 2; do
  ( timeout $((WALL + 480)) python3 -m colf_mb train --method $m --seed $s --init-from $m $F --max-wall-s $WALL --out /tmp/colf-gpu/runs --run-name ${m}_seed$s > $R/train_${m}_seed$s.log 2>&1; echo "train $m $s rc=$?" >> $R/log.txt; stamp "train $m $s" ) &
done; done
sleep 20
OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 python3 -m studies.select_checkpoints /tmp/colf-gpu/runs --every 100 --trials 50 --seed 200 --workers ${WORKERS:-9} --watch --idle-s 900 --top 2 --pack --out $R/selection > $R/selection.txt 2>&1 &
wait
stamp "all done"
