#!/usr/bin/env bash
# driver for the 2026-12-25 (tenth session) GPU batch (issue 21): CoLF on legs with its exploration noise held down.
# In the 2026-12-25 batch (../legged_train_gpu_2026-12-25_h100_lr) every run's exploration std grew under the entropy
# bonus (0.005) to 2.0-2.9 (leader / follower), twice the action clip (1): the sampled commands were mostly at the clip,
# the follower's leader-prediction target (the leader's sampled action) mostly noise, and the curves flat from about
# 80 M env-steps. This batch continues the three lr 3e-4 CoLF picks (seeds 0, 1, 2; seed 2's is the shipped
# colf_legged) with every actor's std set back to 0.5 and no entropy bonus (arm "std"), and the same with the
# follower's leader-prediction weight lambda raised from 0.03 to 0.3 (arm "ce03"), six runs side by side for the same
# wall clock; the recipe otherwise as before (4,096 environments x 24 steps, fixed lr 3e-4). Every 50th checkpoint on
# the host's CPU on the selection set (seed 200, 50 trials) while they train; each run's pick then on the report sets
# (seeds 100-102, 100 trials). Run from /tmp/repo.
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
WALL=${WALL:-1000}; N=${N:-4096}; STD=${STD:-0.5}; CE=${CE:-0.3}
P=docs/results/legged_train_gpu_2026-12-25_h100_lr/selection/picked
F="--robot legged --scenario train --contact free --num-envs $N --num-steps-per-env 24 --schedule fixed --learning-rate 3e-4 --init-from-std $STD --entropy-coef 0 --save-interval 50 --log-interval 10 --torch-threads 1 --total-steps 400000000 --no-progress --device cuda:0"
for job in "std 0 $P/colf_lr3e-4_seed0/model_000450.pt -1" "std 1 $P/colf_lr3e-4_seed1/model_000200.pt -1" "std 2 colf_legged -1" \
           "ce03 0 $P/colf_lr3e-4_seed0/model_000450.pt $CE" "ce03 1 $P/colf_lr3e-4_seed1/model_000200.pt $CE" "ce03 2 colf_legged $CE"; do
  set -- $job; arm=$1; s=$2; init=$3; ce=$4; name=colf_${arm}_seed$s
  ( timeout $((WALL + 480)) python3 -m colf_mb train --method colf --seed $s --init-from $init --ce-coef $ce $F --max-wall-s $WALL --out /tmp/colf-gpu/runs --run-name $name > $R/train_$name.log 2>&1; echo "train $name rc=$?" >> $R/log.txt; stamp "train $name" ) &
done
sleep 60
OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 python3 -m studies.select_checkpoints /tmp/colf-gpu/runs --every 50 --trials 50 --seed 200 --workers ${WORKERS:-9} --watch --idle-s 900 --top 1 --pack --report-seeds 100,101,102 --report-trials 100 --out $R/selection > $R/selection.txt 2>&1 &
wait
stamp "all done"
