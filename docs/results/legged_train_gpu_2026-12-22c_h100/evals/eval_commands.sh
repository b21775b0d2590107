#!/bin/bash
# evaluate the 2026-12-22 15:43 UTC GPU runs (fixed lr 1e-4, 96-step rollouts, 1024 envs) on the CPU, 2 at a time
cd /work/main
D=/tmp/g10/x/legged_train
for m in colf mappo_aac; do for s in 0 1 2; do
  echo "$m $s"
done; done | xargs -P 2 -L 1 bash -c 'OMP_NUM_THREADS=1 python3 -m colf_mb eval --checkpoint '$D'/$0_seed$1/$0_seed$1.pt --robot legged --scenario one_goal --contact free --trials 100 --seed $((100+$1)) --json > /tmp/ev21/$0_seed$1_one_goal_100.json 2> /tmp/ev21/$0_seed$1.err'
echo done > /tmp/ev21/DONE
