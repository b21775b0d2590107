#!/usr/bin/env bash
# driver for the 2026-12-25 (ninth session) GPU batch (issue 21): CoLF on legs trained on from its 56 M-step finals.
# The 2026-12-24h batch (../legged_train_gpu_2026-12-24h_h100_aac) ended with approx-KL 0.0012-0.0014 and clip
# fraction 0.01 per iteration at a fixed lr 1e-4 on 98,304 samples: the updates barely moved the policy. This batch
# continues each CoLF final (weights and observation statistics, fresh optimiser) with the same recipe, at lr 1e-4
# (control, seeds 0 and 2) and at a higher fixed lr LR_HI (seeds 0, 1, 2), and MAPPO (AAC) seed 0 (the shipped
# mappo_aac_legged, its seed-0 final) at LR_HI, six runs side by side for the same wall clock. Every 50th checkpoint
# on the host's CPU on the selection set (seed 200, 50 trials) while they train; each run's pick then on the report
# sets (seeds 100-102, 100 trials). Run from /tmp/repo.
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
WALL=${WALL:-1000}; N=${N:-4096}; LR_HI=${LR_HI:-3e-4}
FIN=docs/results/legged_train_gpu_2026-12-24h_h100_aac/finals
F="--robot legged --scenario train --contact free --num-envs $N --num-steps-per-env 24 --schedule fixed --save-interval 50 --log-interval 10 --torch-threads 1 --total-steps 400000000 --no-progress --device cuda:0"
for job in "colf 0 1e-4 $FIN/colf_n4096_seed0.pt" "colf 2 1e-4 $FIN/colf_n4096_seed2.pt" \
           "colf 0 $LR_HI $FIN/colf_n4096_seed0.pt" "colf 1 $LR_HI $FIN/colf_n4096_seed1.pt" "colf 2 $LR_HI $FIN/colf_n4096_seed2.pt" \
           "mappo_aac 0 $LR_HI mappo_aac_legged"; do set -- $job; m=$1; s=$2; lr=$3; init=$4; name=${m}_lr${lr}_seed$s
  ( timeout $((WALL + 480)) python3 -m colf_mb train --method $m --seed $s --init-from $init --learning-rate $lr $F --max-wall-s $WALL --out /tmp/colf-gpu/runs --run-name $name > $R/train_$name.log 2>&1; echo "train $name rc=$?" >> $R/log.txt; stamp "train $name" ) &
done
sleep 60
OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 python3 -m studies.select_checkpoints /tmp/colf-gpu/runs --every 50 --trials 50 --seed 200 --workers ${WORKERS:-9} --watch --idle-s 900 --top 1 --pack --report-seeds 100,101,102 --report-trials 100 --out $R/selection > $R/selection.txt 2>&1 &
wait
stamp "all done"
